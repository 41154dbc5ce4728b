#!/usr/bin/env bash
# The chair recipe's spread between two training runs on one CPU (issue 3), start to end, resumable:
#   bash scripts/chair_spread.sh [OUT_DIR]
# 1. trains (or resumes) the two from-scratch runs side by side, one torch thread each:
#    `bash scripts/retrain.sh chair runs/chair_s0` and `SEED_SHIFT=10 bash scripts/retrain.sh chair runs/chair_s10`
#    (logs in logs/chair_s0.log, logs/chair_s10.log); each checkpoints every 120 s, so a stop loses at most that;
# 2. when both have their bundles (runs/chair_s0_agg/chair.pt, runs/chair_s10_agg/chair.pt), checks the second
#    against the first (`scripts/check_bundle.sh` into OUT_DIR/spread: the spread itself, at 1, 2 and 3 views, test
#    set and real chairs), then each against the bundled chair (OUT_DIR/check_chair_s0, OUT_DIR/check_chair_s10).
# OUT_DIR defaults to results/v29. Finished evaluations are kept and skipped (check_bundle.sh), so rerunning
# the command after a stop carries on; the checks share their common evaluations (below).
# Run it in the background: setsid nohup bash scripts/chair_spread.sh &
# RUNS=DIR keeps the two runs in DIR instead of runs/, LOGS=DIR their logs instead of logs/; GA=scripts/ga_dry.sh makes the training a dry run and
# CHECK="echo check_bundle.sh" prints the checks instead of running them (tests/test_scripts.py).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-results/v29}"
runs="${RUNS:-runs}"
check="${CHECK:-bash scripts/check_bundle.sh}"
logs="${LOGS:-logs}"
mkdir -p "$logs"
pids=()
for spec in "0 $runs/chair_s0" "10 $runs/chair_s10"; do
  read -r seed run <<< "$spec"
  if [ -f "${run}_agg/chair.pt" ]; then
    echo "$run: finished (${run}_agg/chair.pt)"
  else
    echo "$run: training ($logs/$(basename "$run").log)"
    SEED_SHIFT="$seed" bash scripts/retrain.sh chair "$run" >> "$logs/$(basename "$run").log" 2>&1 &
    pids+=("$!")
  fi
done
for p in "${pids[@]}"; do
  wait "$p" || { echo "a training run failed: see $logs/chair_s0.log and $logs/chair_s10.log" >&2; exit 1; }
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
stamp "$out/spread"
$check chair "$runs/chair_s10_agg/chair.pt" "$out/spread" "$runs/chair_s0_agg/chair.pt"
reuse "$out/spread" baseline "$out/check_chair_s0" bundle
$check chair "$runs/chair_s0_agg/chair.pt" "$out/check_chair_s0"
reuse "$out/spread" bundle "$out/check_chair_s10" bundle
reuse "$out/check_chair_s0" baseline "$out/check_chair_s10" baseline
$check chair "$runs/chair_s10_agg/chair.pt" "$out/check_chair_s10"
echo "done: $out/spread (seed 10 - seed 0), $out/check_chair_s0, $out/check_chair_s10 (each run against the bundled v7)"
