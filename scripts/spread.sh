#!/usr/bin/env bash
# A category's recipe's spread between two training runs on one CPU (issue 3), start to end, resumable:
#   bash scripts/spread.sh chair|airplane [OUT_DIR]
# 1. trains (or resumes) the two from-scratch runs side by side, seed 0 and every seed shifted by 10:
#    chair:    `bash scripts/retrain.sh chair runs/chair_s0` and `SEED_SHIFT=10 bash scripts/retrain.sh chair runs/chair_s10`
#              (one torch thread each), bundles runs/chair_s0_agg/chair.pt, runs/chair_s10_agg/chair.pt;
#    airplane: `bash scripts/retrain_airplane.sh runs/air_s0` and `SEED_SHIFT=10 bash scripts/retrain_airplane.sh
#              runs/air_s10` (one torch thread each, two in their step 2), bundles runs/air_s0_v7_agg2/airplane.pt,
#              runs/air_s10_v7_agg2/airplane.pt;
#    the dataset (data/CATEGORY) is built first, once, so that the two runs do not build it side by side;
#    logs in logs/<run>.log; each stage checkpoints every 120 s, so a stop loses at most that;
# 2. when both have their bundles, checks the second against the first (`scripts/check_bundle.sh` into
#    OUT_DIR/spread: the spread itself, at 1, 2 and 3 views, test set and real meshes), then each against the
#    bundled weights (OUT_DIR/check_<run>, e.g. check_chair_s0).
# OUT_DIR defaults to results/v29 for chair (where its spread is), results/v30 for airplane. Finished evaluations
# are kept and skipped (check_bundle.sh), so rerunning the command after a stop carries on; the checks share their
# common evaluations (below). scripts/chair_spread.sh [OUT_DIR] is `spread.sh chair [OUT_DIR]`.
# Run it in the background: setsid nohup nice -n 19 bash scripts/spread.sh airplane > logs/airplane_spread.log 2>&1 &
# RUNS=DIR keeps the two runs in DIR instead of runs/, LOGS=DIR their logs instead of logs/; GA=scripts/ga_dry.sh makes
# the training a dry run and CHECK="echo check_bundle.sh" prints the checks instead of running them (tests/test_scripts.py).
set -euo pipefail
cd "$(dirname "$0")/.."
# under the kernel's autogroup scheduling a process's nice value counts only within its session's group: a run
# started with setsid gets a group of its own and an equal share of the CPU whatever its nice value, so the
# group is given the same nice value (the training then takes only what the rest leaves)
[ -w /proc/self/autogroup ] && echo "$(nice)" > /proc/self/autogroup 2>/dev/null || true
cat="${1:-}"
case "$cat" in
  chair)    default_out=results/v29; name=chair; retrain=(scripts/retrain.sh chair); bundle_of() { echo "${1}_agg/chair.pt"; } ;;
  airplane) default_out=results/v30; name=air; retrain=(scripts/retrain_airplane.sh); bundle_of() { echo "${1}_v7_agg2/airplane.pt"; } ;;
  *) echo "usage: spread.sh chair|airplane [OUT_DIR] (not '$cat')" >&2; exit 2 ;;
esac
out="${2:-$default_out}"
runs="${RUNS:-runs}"
GA="${GA:-.venv/bin/ga-sketching}"; export GA
check="${CHECK:-bash scripts/check_bundle.sh}"
logs="${LOGS:-logs}"
mkdir -p "$logs"
s0="$runs/${name}_s0"; s10="$runs/${name}_s10"; b0="$(bundle_of "$s0")"; b10="$(bundle_of "$s10")"
if [ ! -f "$b0" ] || [ ! -f "$b10" ]; then
  $GA data build --category "$cat" --count 200 --out "data/$cat" --workers 2   # skips the shapes it holds
fi
pids=()
for spec in "0 $s0 $b0" "10 $s10 $b10"; do
  read -r seed run bundle <<< "$spec"
  if [ -f "$bundle" ]; then
    echo "$run: finished ($bundle)"
  else
    echo "$run: training ($logs/$(basename "$run").log)"
    SEED_SHIFT="$seed" bash "${retrain[@]}" "$run" >> "$logs/$(basename "$run").log" 2>&1 &
    pids+=("$!")
  fi
done
for p in "${pids[@]}"; do
  wait "$p" || { echo "a training run failed: see $logs/$(basename "$s0").log and $logs/$(basename "$s10").log" >&2; exit 1; }
done
# The three checks share evaluations: the spread pairs the two runs' bundles, each run's check pairs its bundle with
# the bundled chair. The spread, the result this script is for, comes first; its two evaluations are then copied as
# the runs' sides of their checks, and the bundled chair's, made by the first check, as the second's baseline, where
# the CPU model is the same (OUT_DIR/*/cpu.txt; check_bundle.sh skips the JSON files already there). Those made on
# another CPU model are not copied (a bundle's figures move slightly with the CPU's kernels): they are made anew.
cpu="$(grep -m1 '^model name' /proc/cpuinfo 2>/dev/null | cut -d: -f2- | sed 's/^ *//')"
cpu="${cpu:-unknown CPU} ($(nproc) cores)"
# stamp DIR: DIR's evaluations are this CPU model's (written once, when DIR is first made)
stamp() { mkdir -p "$1"; [ -s "$1/cpu.txt" ] || echo "$cpu" > "$1/cpu.txt"; }
# reuse FROM_DIR FROM_NAME TO_DIR TO_NAME: FROM_DIR/FROM_NAME_{test,realval}.json as TO_DIR/TO_NAME_*.json
reuse() {
  stamp "$3"
  [ "$(cat "$3/cpu.txt")" = "$cpu" ] && [ -s "$1/cpu.txt" ] && [ "$(cat "$1/cpu.txt")" = "$cpu" ] || return 0
  local set
  for set in test realval; do
    if [ -s "$1/${2}_$set.json" ] && [ ! -s "$3/${4}_$set.json" ]; then
      cp "$1/${2}_$set.json" "$3/${4}_$set.json" && echo "reused $1/${2}_$set.json as $3/${4}_$set.json"
    fi
  done
}
c0="$out/check_${name}_s0"; c10="$out/check_${name}_s10"
stamp "$out/spread"
$check "$cat" "$b10" "$out/spread" "$b0"
reuse "$out/spread" baseline "$c0" bundle
$check "$cat" "$b0" "$c0"
reuse "$out/spread" bundle "$c10" bundle
reuse "$c0" baseline "$c10" baseline
$check "$cat" "$b10" "$c10"
echo "done: $out/spread (seed 10 - seed 0), $c0, $c10 (each run against the bundled $cat weights)"
