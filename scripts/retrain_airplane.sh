#!/usr/bin/env bash
# The bundled airplane weights (v7, 2026-12-20) from scratch, in one command:
#   bash scripts/retrain_airplane.sh [RUN_PREFIX]        (default runs/air_v7)
# The chain RESULTS.md's rounds took, one step after another (each resumable: rerun the same command after
# an interruption; finished stages are skipped):
#   1. scripts/retrain.sh airplane RUN_PREFIX_v6: the v6 recipe (four stages and a second agg stage; a second
#      run reproduced v6 bit for bit). Only its Sketch2Depth t and t* are used below, as the RESULTS runs
#      took them from the v6 bundle file.                                         161 min
#   2. G64D_STEPS=500 scripts/retrain_grid.sh ours RUN_PREFIX_grid RUN_PREFIX_v6_agg/airplane.pt: the 64³
#      chain (single-view network at 32³, four 64³ legs, agg, a second agg stage) on those t and t*
#      (runs/grid64d_ours_*).                                                     4.5 h (16254 s)
#   3. t and t* alone trained further, 3000 + 2000 steps, everything else frozen (runs/s2dlong_air), with
#      two torch threads as that run had: the thread count changes the bits (a 5-step probe with 1 and 2
#      threads gave different tensors)                                             37 min (2222 s)
#   4. G64D_STEPS=500 scripts/retrain_grid.sh ours RUN_PREFIX_v7 RUN_PREFIX_s2d/model.pt: the single-view
#      network and agg (both agg stages) trained again from scratch on the new t's depths
#      (runs/grid64s_*)                                                           4.8 h (17312 s)
# about 12.6 hours of training on the project's 2-core machine (stage times from each run's CSV, one torch
# thread, one other job beside it most of the time). The bundle is RUN_PREFIX_v7_agg2/airplane.pt; copy it
# to assets/weights/airplane.pt only if `ga-sketching eval` says it is better than the bundled one.
set -euo pipefail
cd "$(dirname "$0")/.."
prefix="${1:-runs/air_v7}"
export OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
export GA
bash scripts/retrain.sh airplane "${prefix}_v6"
G64D_STEPS=500 bash scripts/retrain_grid.sh ours "${prefix}_grid" "${prefix}_v6_agg/airplane.pt"
OMP_NUM_THREADS=2 $GA train --category airplane --data data/airplane --out "${prefix}_s2d" --stages s2d,s2d_ref \
    --steps 3000,2000 --lr 1e-3 --lr-min 5e-5 --threads 2 --ckpt-every 120 \
    --net '{"s2d_max_channels": 64, "agg_residual": true, "later_depth": "silhouette"}' \
    --init-from "${prefix}_grid_agg2/model.pt"
G64D_STEPS=500 bash scripts/retrain_grid.sh ours "${prefix}_v7" "${prefix}_s2d/model.pt"
