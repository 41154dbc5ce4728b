#!/usr/bin/env bash
# The bundled airplane weights (v7, 2026-12-20) from scratch, in one command:
#   bash scripts/retrain_airplane.sh [RUN_PREFIX]        (default runs/air_v7)
# Three steps, one after another (each resumable: rerun the same command after an interruption; finished
# stages are skipped):
#   1. Sketch2Depth t and t* as the v6 recipe trains them (the first two stages of scripts/retrain.sh
#      airplane, 1200 + 800 steps, one torch thread), exported as a bundle, RUN_PREFIX_t/airplane.pt. The
#      v7 runs took t and t* from the v6 bundle file, whose storage rounds them (int8 kernels with an fp32
#      scale per output channel, fp16 for the rest), so that rounding is part of the recipe. v6's later
#      stages (single-view network, agg) leave t and t* as they are, so they are left out.   ~10 min
#   2. t and t* trained further from that bundle, 3000 + 2000 steps (as runs/s2dlong_air was), with two
#      torch threads as that run had: the thread count changes the bits.  37 min (49 on an AMX CPU)
#   3. G64D_STEPS=500 scripts/retrain_grid.sh ours RUN_PREFIX_v7 RUN_PREFIX_s2d/model.pt: the single-view
#      network (32³, then four 64³ legs) and agg (two agg stages) trained from scratch on the new t's
#      depths (runs/grid64s_*).                                                   4.8 h (17312 s)
# About 5.6 hours of training on the project's 2-core machine without AMX (stage times from each run's
# CSV, one other job beside it most of the time), plus the data build (~10 min). Run whole on a 2-core CPU
# with AMX (bf16): 4.0 hours of stage time (14474 s: steps 1/2/3 1228/3307/9939 s), plus the data build;
# its bundle was within noise of v7 from three views and on the real airplanes (RESULTS.md, 2026-12-21
# fourth round).
# The bundle's description names the four-step form of this script that made v7: its steps 1, 3 and 4 are
# the steps here; its step 2 (the 64³ chain on v6's t and t*, 4.5 h) fed only step 3, which takes t and t*
# from it and nothing else, and that chain trains with t and t* frozen (tests/test_train.py checks a single
# and an agg stage leave them bit for bit), so leaving it out changes no bit of the bundle.
# The bits depend on the CPU: v6's stages ran on a CPU with AMX, where training runs in bf16 autocast (the
# default; --fp32 turns it off), v7's later steps on one without (fp32). On the same kind of CPU each step
# reran bit for bit (RESULTS.md, 2026-12-20 fourth round); on another kind the bits differ, and so does the
# network by more than the evaluation's interval (a rerun's single-view network from one view: IoU and NC
# better, CD worse than v7's; RESULTS.md, 2026-12-21).
# The bundle is RUN_PREFIX_v7_agg2/airplane.pt; copy it to assets/weights/airplane.pt only if
# `ga-sketching eval` says it is better than the bundled one.
# SEED_SHIFT=N adds N to every stage's seed, steps 1 and 2 included (other initial weights, data order and
# query points; the dataset stays the same): the same recipe run again, to measure the spread between
# training runs (scripts/spread.sh airplane); default 0, as the bundle was made (seed 0 is the train
# command's default, so the default commands are the ones that made v7).
set -euo pipefail
cd "$(dirname "$0")/.."
prefix="${1:-runs/air_v7}"
seed="${SEED_SHIFT:-0}"
case "$seed" in *[!0-9]*|"") echo "SEED_SHIFT must be a whole number, not $seed" >&2; exit 2 ;; esac
seed_text=""; [ "$seed" -ne 0 ] && seed_text=", seed $seed"
export OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
export GA
data=data/airplane
$GA data build --category airplane --count 200 --out "$data" --workers 2
ntrain=$(wc -w < "$data/train.txt" 2>/dev/null || echo "?")   # "?" only in a dry run
$GA train --category airplane --data "$data" --out "${prefix}_t" --stages s2d,s2d_ref --steps 1200,800 \
    --lr 1e-3 --lr-min 5e-5 --points 10000 --threads 1 --ckpt-every 120 --first-views all --pos-weight 2 \
    --seed "$seed" --net '{"s2d_max_channels": 64, "agg_residual": true}'
mkdir -p "${prefix}_t"
cat > "${prefix}_t/description.json" <<EOF
{"data": "$data: 200 procedural airplane shapes (ga-sketching data build --count 200, seed 0), train split ($ntrain)",
 "recipe": "scripts/retrain_airplane.sh step 1: Sketch2Depth t and t* only (stages s2d,s2d_ref of scripts/retrain.sh airplane, steps 1200,800, batch 4, lr 1e-3 cosine to 5e-5, BatchNorm recalibrated, s2d_max_channels 64$seed_text); the rest of the network untrained: a seed for step 2, not weights for the app"}
EOF
$GA export-weights --run "${prefix}_t" --out "${prefix}_t/airplane.pt" --description "${prefix}_t/description.json"
OMP_NUM_THREADS=2 $GA train --category airplane --data "$data" --out "${prefix}_s2d" --stages s2d,s2d_ref \
    --steps 3000,2000 --lr 1e-3 --lr-min 5e-5 --threads 2 --ckpt-every 120 --seed "$seed" \
    --net '{"s2d_max_channels": 64, "agg_residual": true, "later_depth": "silhouette"}' \
    --init-from "${prefix}_t/airplane.pt" --init-modules s2d_first,s2d_ref
G64D_STEPS=500 bash scripts/retrain_grid.sh ours "${prefix}_v7" "${prefix}_s2d/model.pt"
