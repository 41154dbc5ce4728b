#!/usr/bin/env bash
# Paper Table 4 (the depth prior) for airplanes at the app's 64³ grid, with a bundle candidate:
# ours and no-dp trained by scripts/retrain_grid.sh with the same schedule, side by side with one
# torch thread each, then evaluated at 1/2/3 views and compared with each other and with the bundle:
#   bash scripts/table4_grid.sh [RUN_PREFIX] [OUT_DIR]
# RUN_PREFIX_ours_* and RUN_PREFIX_no-dp_* are retrain_grid.sh's stage folders (ours seeds Sketch2Depth
# t and t* from the bundled airplane weights, as the RESULTS.md runs did); G64D_STEPS (default 500,
# here) is its fourth 64³ leg. Then `ga-sketching eval` of both bundles (..._agg2/airplane.pt) on
# data/airplane_test (100 shapes) and data/realval_airplane into OUT_DIR/grid_V_{test,realval}.json,
# the table and the paired differences (eval-table, eval-compare): no-dp against ours, and ours against
# the bundle's own results (results/airplane_test_ours.json, results/realval_airplane_ours.json).
# About 4.5 hours of training per variant, the two side by side, on the 2-core machine of RESULTS.md's 2026-12-19/20
# section (64³ single-view steps ~4 s, agg steps ~8 s, one thread each; an older machine of the 2026-12-18 rounds
# took 11-12 s and 25-28 s), then about ten minutes of evaluations; every step is resumable: rerun the same
# command after an interruption (finished stages and evaluations are skipped). Logs: RUN_PREFIX_V_chain.log.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix="${1:-runs/grid64d}"; out="${2:-results/grid64d_pair}"
export G64D_STEPS="${G64D_STEPS:-500}" OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
export GA
cat=airplane
. scripts/pair_lib.sh
pair_data

chain() {   # one variant: retrain_grid.sh, then the evaluations
  local v=$1 s2d=()
  [ "$v" = ours ] && s2d=(assets/weights/$cat.pt)
  bash scripts/retrain_grid.sh "$v" "${prefix}_$v" "${s2d[@]}"
  eval_sets "$v" "${prefix}_${v}_agg2/$cat.pt" "grid_$v"
}

run_pair
for set in test realval; do
  bundled="results/${cat}_test_ours.json"; [ "$set" = realval ] && bundled="results/realval_${cat}_ours.json"
  $GA eval-table "$bundled" "$out/grid_ours_$set.json" "$out/grid_no-dp_$set.json"
  $GA eval-compare "$out/grid_ours_$set.json" "$out/grid_no-dp_$set.json"
  $GA eval-compare "$bundled" "$out/grid_ours_$set.json"
done
