#!/usr/bin/env bash
# Paper Table 3 for one category: ours (WEIGHTS, default the bundled ones), PIFu and the visual
# hull at 1/2/3 views on the procedural test set and on the imported real meshes:
#   bash scripts/table3.sh chair|airplane OUT_DIR [WEIGHTS] [PIFU_WEIGHTS]
# writes OUT_DIR/{C_test,realval_C}_{ours,pifu,visual-hull}.json (`ga-sketching eval`) and prints
# the table (`ga-sketching eval-table`). Needs data/C_test (`ga-sketching data build --count 100
# --seed 1`) and data/realval_C (`ga-sketching data import`), as RESULTS.md says. Resumable:
# finished files are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
cat="${1:?usage: table3.sh CATEGORY OUT_DIR [WEIGHTS] [PIFU_WEIGHTS]}"; out="$2"
weights="${3:-assets/weights/$cat.pt}"; pifu="${4:-runs/${cat}_pifu/pifu.pt}"
export OMP_NUM_THREADS=1
GA=.venv/bin/ga-sketching
mkdir -p "$out"
for set in "${cat}_test" "realval_$cat"; do
  for v in ours pifu visual-hull; do
    f="$out/${set}_$v.json"
    case "$v" in ours) w=(--weights "$weights") ;; pifu) w=(--weights "$pifu") ;; *) w=() ;; esac
    [ -s "$f" ] || $GA eval --category "$cat" --data "data/$set" --variant "$v" "${w[@]}" --json "$f"
  done
  $GA eval-table "$out/${set}_ours.json" "$out/${set}_pifu.json" "$out/${set}_visual-hull.json"
done
