#!/usr/bin/env bash
# The GNU parallel route of `foresight sweep` (issue 11): emits a 2 x 2 sweep, runs its job list
# with `parallel -j 2` (the same list runs on several machines with --sshlogin), and collects it.
# Exits 77 (ctest's skip code) where GNU parallel is not installed.
#   parallel_test.sh FORESIGHT SOURCE_DIR DATA_ROOT SCRATCH
set -uo pipefail
foresight=$1 source_dir=$2 data=$3 scratch=$4
command -v parallel >/dev/null || { echo "SKIP: parallel not found (apt-get install parallel)"; exit 77; }
fail() { echo "FAIL: $*"; exit 1; }

rm -rf "$scratch" && mkdir -p "$scratch/scenarios"
t=$scratch
cp "$source_dir/scenarios/smoke.yaml" "$t/scenarios/near.yaml"
sed 's/position: \[1.0, 0.0, 0.0\]/position: [1.4, 0.0, 0.0]/' "$source_dir/scenarios/smoke.yaml" \
  > "$t/scenarios/far.yaml"
cmp -s "$t/scenarios/near.yaml" "$t/scenarios/far.yaml" && fail "far.yaml is not moved"
"$foresight" sweep "$t/scenarios" --controllers none,reactive --no-predictor --data "$data" \
  --emit "$t/sweep" || fail "sweep --emit"
[ "$(wc -l < "$t/sweep/jobs.txt")" = 4 ] || fail "jobs.txt has not 4 lines"
# --will-cite: no citation notice; --halt: a failed job fails the command.
(cd "$t" && parallel --will-cite -j 2 --halt soon,fail=1 < "$t/sweep/jobs.txt") \
  > "$t/parallel.out" 2>&1 || { tail -5 "$t/parallel.out"; fail "a job failed under parallel"; }
"$foresight" sweep --collect "$t/sweep" --no-plots || fail "collect"
grep -q "Runs: 4 complete of 4" "$t/sweep/sweep.md" || fail "not 4 complete"
# Each run wrote its own folder: the two placements differ (the far person is further away).
rows=$(grep -c '^far\|^near' "$t/sweep/sweep.csv")
[ "$rows" = 4 ] || fail "sweep.csv has $rows runs, not 4"
near=$(awk -F, '$1 == "near" && $2 == "none" {print $9}' "$t/sweep/sweep.csv")
far=$(awk -F, '$1 == "far" && $2 == "none" {print $9}' "$t/sweep/sweep.csv")
awk -v a="$near" -v b="$far" 'BEGIN { exit !(b > a) }' || fail "d_min far ($far) <= near ($near)"
echo "parallel_test: 4 runs ran under GNU parallel and were collected (d_min near $near, far $far m)"
