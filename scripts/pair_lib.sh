# Sourced by the Table 4 pair scripts (table4_g32.sh, table4_grid.sh); needs GA, cat, prefix and out set,
# and a function `chain VARIANT` that trains one variant and leaves its bundle where `eval_sets` finds it.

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
