#!/usr/bin/env bash
# Paper Table 1: single-view IoU/CD by the first viewpoint, elevation 0/15/30/45 x azimuth
# 0..180 step 30 (28 viewpoints), on the first N test shapes:
#   bash scripts/table1.sh chair|airplane DATA_DIR WEIGHTS N OUT_DIR
# writes OUT_DIR/el<E>_az<A>.json (one `ga-sketching eval --first-view A,E --views 1` each) and
# prints the two grids (`ga-sketching eval-table --grid iou|cd`). Resumable: finished viewpoints
# are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."
cat="${1:?usage: table1.sh CATEGORY DATA_DIR WEIGHTS N OUT_DIR}"; data="$2"; weights="$3"; n="$4"; out="$5"
export OMP_NUM_THREADS=1
GA=.venv/bin/ga-sketching
mkdir -p "$out"
for el in 0 15 30 45; do
  for az in 0 30 60 90 120 150 180; do
    f="$out/el${el}_az${az}.json"
    [ -s "$f" ] || $GA eval --category "$cat" --data "$data" --variant ours --weights "$weights" --views 1 \
        --first-view "$az,$el" --limit "$n" --json "$f"
  done
done
$GA eval-table --grid iou "$out"/el*_az*.json
$GA eval-table --grid cd "$out"/el*_az*.json
