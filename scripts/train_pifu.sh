#!/usr/bin/env bash
# Train the PIFu baseline (pixel-aligned implicit function, paper Table 2-3 comparison) for a
# category and export its bundle to RUN_DIR/pifu.pt (resumable: rerun after an interruption):
#   bash scripts/train_pifu.sh chair|airplane [STEPS] [RUN_DIR]
# Same data, batch, points, lr schedule and thread count as scripts/retrain.sh; 1-3 views per step.
set -euo pipefail
cd "$(dirname "$0")/.."
cat="${1:?usage: train_pifu.sh chair|airplane [STEPS] [RUN_DIR]}"
steps="${2:-800}"
run="${3:-runs/${cat}_pifu}"
export OMP_NUM_THREADS=1
GA=.venv/bin/ga-sketching
$GA data build --category "$cat" --count 200 --out "data/$cat" --workers 2
$GA train --category "$cat" --data "data/$cat" --out "$run" --stages pifu --steps "$steps" \
    --lr 1e-3 --lr-min 5e-5 --points 10000 --threads 1 --ckpt-every 120 --net '{"variant": "pifu"}'
desc="$run/description.json"
ntrain=$(wc -w < "data/$cat/train.txt")
cat > "$desc" <<JSON
{"data": "data/$cat: 200 procedural $cat shapes (ga-sketching data build --count 200, seed 0), train split ($ntrain)",
 "recipe": "scripts/train_pifu.sh $cat $steps: stage pifu, batch 4, 1-3 views per step, lr 1e-3 cosine to 5e-5, 10000 points, bf16 autocast"}
JSON
$GA export-weights --run "$run" --out "$run/pifu.pt" --description "$desc"
