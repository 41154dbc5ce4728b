#!/usr/bin/env bash
# Paper Table 4 (the depth prior) for airplanes (or chairs) as a controlled pair that fits one session on the
# project's 2-core CPU: ours and no-dp trained alike on a 32³ grid (8x fewer voxels than the app's
# 64³), side by side with one torch thread each, then evaluated at 1/2/3 views:
#   bash scripts/table4_g32.sh [RUN_PREFIX] [OUT_DIR] [CATEGORY]
# (CATEGORY airplane, the default, or chair; below, C)
# per variant V: the single-view stage (700 steps, lr 1e-3; ours lifts the bundled weights'
# Sketch2Depth, `--init-modules s2d_first,s2d_ref`), the agg stage on it (AGG_STEPS, default 400,
# lr 1e-3, seed 0), the bundle RUN_PREFIX_agg_V/C.pt (ours used with later_depth silhouette,
# as the bundles are), and `ga-sketching eval` on data/C_test (100 shapes) and on
# data/realval_C (the imported ../shared/realval/C meshes) into OUT_DIR/g32_agg_V_{test,realval}.json;
# then the table and the paired differences (eval-table, eval-compare). A diagnostic of the method,
# not a bundle: the app and the paper use 64³. Wall time and results: RESULTS.md (2026-12-18, fourth
# round). Every step is resumable: rerun the same command (finished evaluations are skipped).
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/pair_lib.sh
g32_args "$@"
pair_data
bundle_commit() { git log -1 --format=%h -- "assets/weights/$cat.pt" 2>/dev/null || echo "?"; }

chain() {   # one variant, start to end
  local v=$1 init=() use=() s2d_text="" common
  g32_flags "$v"
  if [ "$v" = ours ]; then
    init=(--init-from "assets/weights/$cat.pt" --init-modules s2d_first,s2d_ref); use=(--later-depth silhouette)
    s2d_text="; Sketch2Depth t and t* from the bundled $cat weights (assets/weights/$cat.pt of commit $(bundle_commit)); used with later_depth silhouette"
  fi
  $GA train "${common[@]}" --out "${prefix}_$v" --stages single --steps 700 --lr 1e-3 "${init[@]}"
  $GA train "${common[@]}" --out "${prefix}_agg_$v" --stages agg --steps "$agg_steps" --lr 1e-3 --seed 0 \
      --init-from "${prefix}_$v/model.pt"
  mkdir -p "${prefix}_agg_$v"
  cat > "${prefix}_agg_$v/description.json" <<EOF
{"data": "data/$cat: 200 procedural $cat shapes (ga-sketching data build --count 200, seed 0), train split",
 "recipe": "scripts/table4_g32.sh ($v): single-view stage 700 steps at a 32^3 grid (lr 1e-3), agg $agg_steps steps (lr 1e-3, seed 0); lr cosine to 5e-5, batch 4, 10000 points, all 120 views, residual agg, occupancy BCE pos weight 2, s2d_max_channels 64$s2d_text"}
EOF
  $GA export-weights --run "${prefix}_agg_$v" --out "${prefix}_agg_$v/$cat.pt" \
      --description "${prefix}_agg_$v/description.json" "${use[@]}"
  eval_sets "$v" "${prefix}_agg_$v/$cat.pt" "g32_agg_$v"
}

run_pair
for set in test realval; do
  $GA eval-table "$out/g32_agg_ours_$set.json" "$out/g32_agg_no-dp_$set.json"
  $GA eval-compare "$out/g32_agg_ours_$set.json" "$out/g32_agg_no-dp_$set.json"
done
