#!/usr/bin/env bash
# The chair recipe's spread between two training runs on one CPU (issue 3), start to end, resumable:
#   bash scripts/chair_spread.sh [OUT_DIR]
# 1. trains (or resumes) the two from-scratch runs side by side, one torch thread each:
#    `bash scripts/retrain.sh chair runs/chair_s0` and `SEED_SHIFT=10 bash scripts/retrain.sh chair runs/chair_s10`
#    (logs in logs/chair_s0.log, logs/chair_s10.log); each checkpoints every 120 s, so a stop loses at most that;
# 2. when both have their bundles (runs/chair_s0_agg/chair.pt, runs/chair_s10_agg/chair.pt), checks each against
#    the bundled chair (`scripts/check_bundle.sh`, into OUT_DIR/check_chair_s0 and OUT_DIR/check_chair_s10) and the
#    second against the first (OUT_DIR/spread: the spread itself, at 1, 2 and 3 views, test set and real chairs).
# OUT_DIR defaults to results/v29. Finished evaluations are kept and skipped (check_bundle.sh), so rerunning
# the command after a stop carries on. Run it in the background: setsid nohup bash scripts/chair_spread.sh &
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
for s in s0 s10; do
  $check chair "$runs/chair_${s}_agg/chair.pt" "$out/check_chair_${s}"
done
$check chair "$runs/chair_s10_agg/chair.pt" "$out/spread" "$runs/chair_s0_agg/chair.pt"
echo "done: $out/check_chair_s0, $out/check_chair_s10 (each run against the bundled v7), $out/spread (seed 10 - seed 0)"
