#!/usr/bin/env bash
# The coarse-to-fine (32³ -> 64³ warm start) airplane chain of RESULTS.md (2026-12-17 rounds), as the
# runs/g32* folders were made:
#   bash scripts/retrain_grid.sh [ours|no-dp] [RUN_PREFIX] [S2D_FROM]
# ours:  Sketch2Depth t and t* (1200 + 800 steps, skipped when S2D_FROM, a bundle or run whose
#        s2d_first/s2d_ref tensors seed them, is given: the RESULTS runs took the v6 airplane bundle's,
#        `git show d46b9bf:assets/weights/airplane.pt`), then the single-view stage at 32³ (700 steps,
#        lr 1e-3), then at 64³ from the 32³ tensors (the conv kernels do not depend on the grid) in three
#        legs (120 steps lr 5e-4 seed 0, 90 lr 3e-4 seed 1, 300 lr 3e-4 seed 2; each cosine to 5e-5),
#        then agg (400 steps lr 1e-3, t* later depths) and a second agg stage (800 steps lr 5e-4 seed 1,
#        silhouette later depths); the bundle is exported with --later-depth silhouette.
#        AGG2_DEPTH=reference trains that second stage with t* on the rendered reference depth instead
#        (the v6 recipe; runs/g32to64e_agg_ours_ref), and USE_DEPTH=reference|silhouette sets the
#        bundle's default later-view depth (export-weights --later-depth; default silhouette).
#        G64D_STEPS=N adds a fourth 64³ leg of N steps (lr 3e-4 seed 3) into RUN_PREFIX_g64d, and agg
#        starts from it (runs/g32to64f_ours was N=500: less stray surface from one view, RESULTS.md
#        2026-12-18 third round); default 0, the chain as runs/g32to64[abc]_* were made.
#        SEED_SHIFT=N adds N to every stage's seed (the 32³ stage's and the Sketch2Depth stages' 0 too):
#        the same recipe with other initial weights, data order and query points, to measure the
#        spread between training runs (RESULTS.md 2026-12-21 second round); default 0.
#        DATA=DIR trains every stage on DIR instead of data/airplane (a folder made by `data resample`
#        from data/airplane, e.g. data/airplane_tight25; it must exist, the script does not build it).
# no-dp: the same schedule without the Sketch2Depth stages (the variant has no depth prior).
# Every stage is resumable: rerun the same command after an interruption. Each stage's folder is
# RUN_PREFIX_<stage> (default runs/grid_<variant>_...); the final bundle is ..._agg2/airplane.pt
# (..._agg/airplane.pt with AGG2_STEPS=0, which leaves the second agg stage out; default 800 steps,
# as the airplane v7 bundle was made: scripts/retrain_airplane.sh).
# Copy it to assets/weights/airplane.pt only if `ga-sketching eval` says it is better than the
# bundled one. Wall times on the project's 2-core machine are in RESULTS.md (per-step costs in each
# run's CSV logs). One torch thread per run (OMP_NUM_THREADS=1); two runs (ours and no-dp) fit the
# two cores side by side.
set -euo pipefail
cd "$(dirname "$0")/.."
variant="${1:-ours}"
prefix="${2:-runs/grid_${variant}}"
s2d_from="${3:-}"
s2d_text=""
case "$variant" in ours|no-dp) ;; *) echo "variant must be ours or no-dp, not $variant" >&2; exit 2 ;; esac
agg2_depth="${AGG2_DEPTH:-silhouette}"; use_depth="${USE_DEPTH:-silhouette}"; g64d_steps="${G64D_STEPS:-0}"
agg2_steps="${AGG2_STEPS:-800}"; shift_="${SEED_SHIFT:-0}"
case "$g64d_steps" in *[!0-9]*|"") echo "G64D_STEPS must be a whole number of steps, not $g64d_steps" >&2; exit 2 ;; esac
case "$agg2_steps" in *[!0-9]*|"") echo "AGG2_STEPS must be a whole number of steps, not $agg2_steps" >&2; exit 2 ;; esac
case "$shift_" in *[!0-9]*|"") echo "SEED_SHIFT must be a whole number, not $shift_" >&2; exit 2 ;; esac
seed() { echo $(($1 + shift_)); }   # a stage's seed under SEED_SHIFT
for m in "$agg2_depth" "$use_depth"; do
  case "$m" in reference|silhouette) ;; *) echo "AGG2_DEPTH and USE_DEPTH must be reference or silhouette, not $m" >&2; exit 2 ;; esac
done
export OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
cat=airplane
data="${DATA:-data/$cat}"
common=(--category "$cat" --data "$data" --points 10000 --threads 1 --ckpt-every 120 --first-views all
        --pos-weight 2 --lr-min 5e-5 --variant "$variant")
net64='{"s2d_max_channels": 64, "agg_residual": true}'
net32='{"s2d_max_channels": 64, "agg_residual": true, "grid": 32}'

if [ -z "${DATA:-}" ]; then
  $GA data build --category "$cat" --count 200 --out "$data" --workers 2
  data_text="$data: 200 procedural $cat shapes (ga-sketching data build --count 200, seed 0)"
elif [ -f "$data/train.txt" ]; then
  data_text="$data (its meta.json says how it was made)"
else
  echo "DATA=$data has no train.txt: make it first (ga-sketching data resample --data data/$cat --out $data ...)" >&2; exit 2
fi
ntrain=$(wc -w < "$data/train.txt" 2>/dev/null || echo "?")   # "?" only in a dry run (GA=scripts/ga_dry.sh)

if [ "$variant" = ours ]; then
  if [ -z "$s2d_from" ]; then
    $GA train "${common[@]}" --out "${prefix}_s2d" --stages s2d,s2d_ref --steps 1200,800 --lr 1e-3 --seed "$(seed 0)" --net "$net64"
    s2d_from="${prefix}_s2d/model.pt"; s2d_text="Sketch2Depth t and t* 1200 + 800 steps (lr 1e-3); "
  else
    s2d_text="Sketch2Depth t and t* seeded from $s2d_from; "
  fi
  $GA train "${common[@]}" --out "${prefix}_g32" --stages single --steps 700 --lr 1e-3 --seed "$(seed 0)" --net "$net32" \
      --init-from "$s2d_from" --init-modules s2d_first,s2d_ref
  carried=s2d_first,s2d_ref,lifting,ifnet
else
  $GA train "${common[@]}" --out "${prefix}_g32" --stages single --steps 700 --lr 1e-3 --seed "$(seed 0)" --net "$net32"
  carried=lifting,ifnet
fi
$GA train "${common[@]}" --out "${prefix}_g64a" --stages single --steps 120 --lr 5e-4 --seed "$(seed 0)" --net "$net64" \
    --init-from "${prefix}_g32/model.pt" --init-modules "$carried"
$GA train "${common[@]}" --out "${prefix}_g64b" --stages single --steps 90 --lr 3e-4 --seed "$(seed 1)" --net "$net64" \
    --init-from "${prefix}_g64a/model.pt" --init-modules "$carried"
$GA train "${common[@]}" --out "${prefix}_g64c" --stages single --steps 300 --lr 3e-4 --seed "$(seed 2)" --net "$net64" \
    --init-from "${prefix}_g64b/model.pt" --init-modules "$carried"
trunk="${prefix}_g64c"; leg4_text=""
if [ "$g64d_steps" -gt 0 ]; then
  $GA train "${common[@]}" --out "${prefix}_g64d" --stages single --steps "$g64d_steps" --lr 3e-4 --seed "$(seed 3)" --net "$net64" \
      --init-from "${prefix}_g64c/model.pt" --init-modules "$carried"
  trunk="${prefix}_g64d"; leg4_text=", then a fourth 64^3 leg of $g64d_steps steps (lr 3e-4, seed $(seed 3))"
fi
$GA train "${common[@]}" --out "${prefix}_agg" --stages agg --steps 400 --lr 1e-3 --seed "$(seed 0)" --net "$net64" \
    --init-from "$trunk/model.pt"
# the later views' depth (NetConfig.later_depth) means nothing to no-dp, which has no Sketch2Depth
if [ "$variant" = ours ]; then
  net_agg2="{\"s2d_max_channels\": 64, \"agg_residual\": true, \"later_depth\": \"$agg2_depth\"}"
  use=(--later-depth "$use_depth"); use_text="; used with later_depth '$use_depth'"
  agg2_text=", $agg2_depth later depths"
else
  net_agg2="$net64"; use=(); use_text=""; agg2_text=""
fi
if [ "$agg2_steps" -gt 0 ]; then
  $GA train "${common[@]}" --out "${prefix}_agg2" --stages agg --steps "$agg2_steps" --lr 5e-4 --seed "$(seed 1)" --net "$net_agg2" \
      --init-from "${prefix}_agg/model.pt"
  final="${prefix}_agg2"; agg2_text=", a second agg stage $agg2_steps steps (lr 5e-4, seed $(seed 1)$agg2_text)"
else
  final="${prefix}_agg"; agg2_text=", no second agg stage"
fi

desc="$final/description.json"; mkdir -p "$final"
cat > "$desc" <<EOF
{"data": "$data_text, train split ($ntrain)",
 "recipe": "scripts/retrain_grid.sh $variant: ${s2d_text}single-view stage 700 steps at a 32^3 grid (lr 1e-3, seed $(seed 0)), then 120+90+300 steps at 64^3 warm-started from it (lr 5e-4, 3e-4, 3e-4; seeds $(seed 0),$(seed 1),$(seed 2))$leg4_text, agg 400 steps (lr 1e-3, seed $(seed 0))$agg2_text; every lr cosine to 5e-5, batch 4, 10000 points, single-view stage on all 120 views, residual agg, occupancy BCE pos weight 2, s2d_max_channels 64$use_text"}
EOF
$GA export-weights --run "$final" --out "$final/$cat.pt" --description "$desc" "${use[@]}"
