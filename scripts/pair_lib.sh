# Sourced by the Table 4 and 5 pair scripts (table4_g32.sh, table5_g32.sh, table4_grid.sh); pair_data and
# eval_sets need GA, cat, prefix and out set (g32_args sets them for the 32³ scripts), run_pair a function
# `chain VARIANT` that trains one variant and leaves its bundle where `eval_sets` finds it.

# g32_args [RUN_PREFIX] [OUT_DIR] [CATEGORY]: the 32³ scripts' arguments and AGG_STEPS, checked
g32_args() {
  prefix="${1:-runs/g32}"; out="${2:-results/g32_pair}"; cat="${3:-airplane}"; agg_steps="${AGG_STEPS:-400}"
  case "$cat" in airplane|chair) ;; *) echo "category must be airplane or chair, not $cat" >&2; exit 2 ;; esac
  case "$agg_steps" in *[!0-9]*) echo "AGG_STEPS must be a whole number of steps, not $agg_steps" >&2; exit 2 ;; esac
  export OMP_NUM_THREADS=1
  GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
}

# g32_flags VARIANT: the 32³ scripts' common `ga-sketching train` flags for VARIANT, into the array `common`
# (declare `local common` in the caller to keep it local)
g32_flags() {
  common=(--category "$cat" --data "data/$cat" --points 10000 --threads 1 --ckpt-every 120 --first-views all
          --pos-weight 2 --lr-min 5e-5 --variant "$1" --net '{"s2d_max_channels": 64, "agg_residual": true, "grid": 32}')
}

# the training data, the test set and the imported real meshes, once, before the two chains fork
pair_data() {
  $GA data build --category "$cat" --count 200 --out "data/$cat" --workers 2
  $GA data build --category "$cat" --seed 1 --count 100 --split test --out "data/${cat}_test" --workers 2
  $GA data import --category "$cat" --meshes "../shared/realval/$cat" --out "data/realval_$cat"
  mkdir -p "$out" "$(dirname "$prefix")"
}

# eval_sets VARIANT WEIGHTS NAME: 1/2/3 views on both sets into $out/NAME_{test,realval}.json (finished ones skipped)
eval_sets() {
  local v=$1 w=$2 name=$3 set f data
  for set in test realval; do
    f="$out/${name}_$set.json"; data="data/${cat}_test"; [ "$set" = realval ] && data="data/realval_$cat"
    [ -s "$f" ] || $GA eval --category "$cat" --data "$data" --views 1,2,3 --variant "$v" --weights "$w" --json "$f"
  done
}

# ours and no-dp side by side (one torch thread each), each into ${prefix}_V_chain.log; fails if either does
run_pair() {
  local ours_pid nodp_pid status=0
  chain ours > "${prefix}_ours_chain.log" 2>&1 & ours_pid=$!
  chain no-dp > "${prefix}_no-dp_chain.log" 2>&1 & nodp_pid=$!
  wait "$ours_pid" || { echo "ours failed: see ${prefix}_ours_chain.log" >&2; status=1; }
  wait "$nodp_pid" || { echo "no-dp failed: see ${prefix}_no-dp_chain.log" >&2; status=1; }
  [ "$status" = 0 ] || return 1
  cat "${prefix}_ours_chain.log" "${prefix}_no-dp_chain.log"
}
