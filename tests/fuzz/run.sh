#!/usr/bin/env bash
# `make fuzz`: runs each libFuzzer target SECONDS on its seeds plus what earlier runs found (BUILD/corpus/<reader>;
# the committed seeds stay as they are) and prints, per reader, the inputs run, the rate and the crashes. A crash,
# sanitizer report, leak, out-of-memory (2 GB) or hang (10 s) stops that target and leaves the input in
# BUILD/findings/<reader>/: it goes to tests/fuzz/regress/<reader>/ with the fix. Exit 1 when anything was found.
#   tests/fuzz/run.sh BUILD SECONDS READER...
set -uo pipefail
build=$1 seconds=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
found=0
printf '%-11s %9s %8s %9s %8s\n' reader inputs seconds inputs/s crashes
for r in "$@"; do
  seeds=$here/corpus/$r
  [ "$r" = annotation ] && seeds=$here/../../datasets/annotations
  dirs=("$build/corpus/$r" "$seeds")
  [ -d "$here/regress/$r" ] && dirs+=("$here/regress/$r")
  mkdir -p "$build/corpus/$r" "$build/findings/$r"
  log=$build/fuzz_$r.log
  start=$(date +%s.%N)
  FUNCO_TEST_TMP=$build/test_tmp "$build/tests/fuzz/fuzz_$r" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$build/findings/$r/" "${dirs[@]}" >"$log" 2>&1
  rc=$?
  took=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { print b - a }')
  inputs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  crashes=$(find "$build/findings/$r" -type f -newermt "@${start%.*}" | wc -l)
  [ $rc -eq 0 ] || [ "$crashes" -gt 0 ] || crashes="rc=$rc"
  printf '%-11s %9s %8.0f %9.0f %8s\n' "$r" "${inputs:-?}" "$took" "$(awk -v n="${inputs:-0}" -v t="$took" 'BEGIN { print n / t }')" "$crashes"
  [ $rc -eq 0 ] || { found=1; echo "  $r: see $log"; }
done
exit $found
