#!/usr/bin/env bash
# Does a retrained bundle reproduce the bundled one's numbers? Both evaluated here, paired:
#   bash scripts/check_bundle.sh CATEGORY BUNDLE [OUT_DIR] [BASELINE]
# OUT_DIR defaults to results/check_CATEGORY, BASELINE to assets/weights/CATEGORY.pt. Each bundle is evaluated
# with `ga-sketching eval --views 1,2,3 --variant ours` on the procedural test set (data/CATEGORY_test, in two
# shards side by side, one torch thread each, then merged) and on the imported real meshes
# (data/realval_CATEGORY, both bundles side by side); then `eval-compare` prints BUNDLE - BASELINE per view count
# and metric with paired 95 % intervals and a verdict ("within noise", "B higher", "B lower"). The baseline is
# evaluated here too, not read from results/: a bundle's figures move slightly with the CPU's kernels.
# REAL_MESHES=DIR takes the real meshes from DIR instead of ../shared/realval/CATEGORY; where there are none, the
# check is the test set's alone (and says so).
# The data are made first where missing (data build / data import skip the shapes they already hold).
# Finished JSON files are kept and skipped, so an interrupted check carries on where it stopped.
# LIMIT=N evaluates only the first N shapes of each set, into files named *_firstN*: a smoke run of the script,
# not a check (the intervals need all the shapes).
# VIEWS=1 (or 1,2) evaluates only those view counts, into files named *_views1*: e.g. the first view of a run
# whose single-view stage has finished while its agg stages still train (they leave the one-view result as it is).
# Measured for airplane bundles on the project's 2-core machine (two shards side by side): the test set 188 s per
# bundle alone on the machine (7.5 min for the whole check), 389-394 s with a training job beside it; the 16 real
# airplanes 64 s alone, about 2 min beside (RESULTS.md, 2026-12-21).
set -euo pipefail
cd "$(dirname "$0")/.."
cat="${1:-}"; bundle="${2:-}"; out="${3:-results/check_${cat}}"; base="${4:-assets/weights/${cat}.pt}"
case "$cat" in chair|airplane) ;; *) echo "usage: check_bundle.sh CATEGORY BUNDLE [OUT_DIR] [BASELINE] (CATEGORY chair or airplane, not '$cat')" >&2; exit 2 ;; esac
for f in "$bundle" "$base"; do
  [ -f "$f" ] || { echo "no bundle file '$f' (BUNDLE is a file made by ga-sketching export-weights)" >&2; exit 2; }
done
limit="${LIMIT:-}"
case "$limit" in *[!0-9]*) echo "LIMIT must be a whole number of shapes, not $limit" >&2; exit 2 ;; esac
views="${VIEWS:-1,2,3}"
[[ "$views" =~ ^[1-9](,[1-9])*$ ]] || { echo "VIEWS must be view counts like 1 or 1,2,3, not '$views'" >&2; exit 2; }
export OMP_NUM_THREADS=1
GA="${GA:-.venv/bin/ga-sketching}"   # GA=scripts/ga_dry.sh: a dry run that only parses each command
test_data="data/${cat}_test"; real_data="data/realval_${cat}"; real_meshes="${REAL_MESHES:-../shared/realval/${cat}}"
$GA data build --category "$cat" --seed 1 --count 100 --split test --out "$test_data" --workers 2
if [ -d "$real_meshes" ]; then
  $GA data import --category "$cat" --meshes "$real_meshes" --out "$real_data"
else
  echo "no $real_meshes: the real-mesh check is left out" >&2; real_data=""
fi
mkdir -p "$out"

# run: the commands given, each a background job; fails if any of them does
run() {
  local pids=() status=0 p
  for c in "$@"; do eval "$c" & pids+=($!); done
  for p in "${pids[@]}"; do wait "$p" || status=1; done
  return "$status"
}
# ev NAME WEIGHTS DATA [K/N]: the eval command line for NAME's JSON (empty when that file is already there)
ev() {
  local f="$out/$1.json"; [ -n "${4:-}" ] && f="$out/$1.${4%/*}.json"
  [ -s "$f" ] && return 0
  echo "$GA eval --category $cat --data $3 --views $views --variant ours --weights '$2' --json '$f'${4:+ --shard $4}${limit:+ --limit $limit}"
}
# a smoke run's files (and those of other view counts) are named apart, so a full check never takes them for its own
tag="${limit:+_first$limit}"; [ "$views" = 1,2,3 ] || tag="${tag}_views${views//,/}"
for name in baseline bundle; do
  w="$base"; [ "$name" = bundle ] && w="$bundle"
  t="$name${tag}_test"
  if [ ! -s "$out/$t.json" ]; then
    run "$(ev "$t" "$w" "$test_data" 1/2)" "$(ev "$t" "$w" "$test_data" 2/2)"
    $GA eval-merge --json "$out/$t.json" "$out/$t.1.json" "$out/$t.2.json"
  fi
done
[ -z "$real_data" ] || run "$(ev "baseline${tag}_realval" "$base" "$real_data")" "$(ev "bundle${tag}_realval" "$bundle" "$real_data")"

echo "== $cat, procedural test set ($test_data): $bundle - $base"
$GA eval-compare "$out/baseline${tag}_test.json" "$out/bundle${tag}_test.json"
if [ -n "$real_data" ]; then
  echo "== $cat, real meshes ($real_data): $bundle - $base"
  $GA eval-compare "$out/baseline${tag}_realval.json" "$out/bundle${tag}_realval.json"
fi
