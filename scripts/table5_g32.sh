#!/usr/bin/env bash
# Paper Table 5 (the aggregation) on the 32³ networks of scripts/table4_g32.sh, run with the same
# RUN_PREFIX, OUT_DIR and CATEGORY once ours' single-view stage there has finished:
#   bash scripts/table5_g32.sh [RUN_PREFIX] [OUT_DIR] [CATEGORY]
# updater: Delanoy et al.'s iterative updater trained with ours' agg schedule exactly (AGG_STEPS,
# default 400, lr 1e-3, seed 0) on the frozen single-view network RUN_PREFIX_ours, exported to
# RUN_PREFIX_agg_updater/C.pt (later_depth silhouette, as ours); avg: the running mean of the lifted
# volumes in place of the agg module (nothing to train: ours' bundle RUN_PREFIX_agg_ours/C.pt).
# Both evaluated at 1/2/3 views on data/C_test and data/realval_C into
# OUT_DIR/g32_{agg_updater,avg}_{test,realval}.json, then the table with ours and the paired
# differences against ours. Resumable: rerun the same command.
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/pair_lib.sh
g32_args "$@"
need() {   # need FILE: what table4_g32.sh makes (skipped in a dry run)
  [ "${GA##*/}" = ga_dry.sh ] || [ -s "$1" ] ||
    { echo "$1 is missing: run bash scripts/table4_g32.sh $prefix $out $cat first" >&2; exit 2; }
}
need "${prefix}_ours/model.pt"
mkdir -p "$out" "${prefix}_agg_updater"

g32_flags updater
$GA train "${common[@]}" --out "${prefix}_agg_updater" --stages agg --steps "$agg_steps" --lr 1e-3 --seed 0 --init-from "${prefix}_ours/model.pt"
cat > "${prefix}_agg_updater/description.json" <<EOF
{"data": "data/$cat: 200 procedural $cat shapes (ga-sketching data build --count 200, seed 0), train split",
 "recipe": "scripts/table5_g32.sh (updater): Delanoy et al.'s updater, $agg_steps agg-stage steps (lr 1e-3 cosine to 5e-5, seed 0, batch 4, 10000 points, all 120 views, occupancy BCE pos weight 2) on the frozen 32^3 single-view network ${prefix}_ours of scripts/table4_g32.sh; used with later_depth silhouette"}
EOF
$GA export-weights --run "${prefix}_agg_updater" --out "${prefix}_agg_updater/$cat.pt" \
    --description "${prefix}_agg_updater/description.json" --later-depth silhouette
eval_sets updater "${prefix}_agg_updater/$cat.pt" g32_agg_updater
need "${prefix}_agg_ours/$cat.pt"
eval_sets avg "${prefix}_agg_ours/$cat.pt" g32_avg

for set in test realval; do
  $GA eval-table "$out/g32_agg_ours_$set.json" "$out/g32_agg_updater_$set.json" "$out/g32_avg_$set.json"
  $GA eval-compare "$out/g32_agg_ours_$set.json" "$out/g32_agg_updater_$set.json"
  $GA eval-compare "$out/g32_agg_ours_$set.json" "$out/g32_avg_$set.json"
done
