#!/usr/bin/env bash
# The animal bundle v3 from v2: v2's networks kept as they are (frozen), its aggregation module replaced
# by a residual one (NetConfig.agg_residual: A_i = A_{i-1} + agg(A_{i-1}, V_i), starting as the identity
# on A_{i-1}) trained for 120 steps on 2-3 views:
#   bash scripts/animal_agg.sh [RUN_DIR]
# v2's own agg (150 steps, not residual) made heads worse from a second view on: IoU 0.808 from one view,
# 0.544 and 0.527 from two and three (20 test heads, RESULTS.md "Cartoon animal heads", 2026-12-22).
# The v2 bundle comes from git (the commit that added it) unless BASE=PATH names a copy of it.
# STEPS=N trains N agg steps instead of 120 (v3's).
# Resumable: rerun the same command. The bundle lands in RUN_DIR/animal.pt; copy it to
# assets/weights/animal.pt only if `ga-sketching eval` says it is better than the bundled one.
set -euo pipefail
cd "$(dirname "$0")/.."
run="${1:-runs/animal_v3}"
steps="${STEPS:-120}"
export OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
v2_commit=042c4d2                    # "Second training round": the v2 animal bundle
mkdir -p "$run"
base="${BASE:-$run/animal_v2.pt}"
if [ -z "${BASE:-}" ] && [ ! -s "$base" ]; then
  if ! git show "$v2_commit:assets/weights/animal.pt" > "$base.part" 2>/dev/null; then
    rm -f "$base.part"
    echo "the v2 animal bundle needs this repository's git history (commit $v2_commit); or set BASE=PATH to a copy of it" >&2
    exit 2
  fi
  mv "$base.part" "$base"
fi

$GA data build --category animal --count 200 --out data/animal --workers 2
ntrain=$(wc -w < data/animal/train.txt 2>/dev/null || echo "?")   # "?" only in a dry run
$GA train --category animal --data data/animal --out "$run" --stages agg --steps "$steps" \
    --lr 1e-3 --lr-min 5e-5 --points 10000 --threads 1 --ckpt-every 120 \
    --net '{"s2d_max_channels": 64, "agg_residual": true}' --init-from "$base"
cat > "$run/description.json" <<EOF
{"data": "data/animal: 200 procedural cartoon animal heads (ga-sketching data build --count 200, seed 0), train split ($ntrain)",
 "recipe": "scripts/animal_agg.sh: the v2 animal bundle (commit $v2_commit; scripts/retrain.sh animal of then: stages s2d,s2d_ref,single,agg, steps 600,400,800,150, batch 4, lr 1e-3 cosine to 5e-5, 10000 points, bf16 autocast, s2d_max_channels 64) with everything but agg frozen and a new residual agg (agg_residual) trained $steps steps on 2-3 views, batch 4, lr 1e-3 cosine to 5e-5, 10000 points, plain BCE, bf16 autocast where the CPU has AMX (else fp32), seed 0"}
EOF
$GA export-weights --run "$run" --out "$run/animal.pt" --description "$run/description.json"
