#!/usr/bin/env bash
# Runs the libFuzzer targets built in <fuzz build dir>/fuzz (make fuzz; docs/testing.md, "Fuzzing"),
# one after another, each until FUZZ_RUNS executions or FUZZ_SECONDS seconds, whichever comes first.
# Inputs start from tests/fuzz/<target>/corpus and crashers (a crasher that still crashes stops the
# target at once); new corpus inputs go to <dir>/corpus/<target>, findings to <dir>/findings/<target>/.
# Usage: scripts/fuzz.sh <fuzz build dir> <target>...   Exit status 1 when any target had a finding.
set -uo pipefail

dir=$1
shift
runs=${FUZZ_RUNS:-1000000}
seconds=${FUZZ_SECONDS:-600}
root=$(cd "$(dirname "$0")/.." && pwd)
# libhdf5's own leaks on corrupt files are suppressed (tests/fuzz/lsan.supp); ours are findings.
export LSAN_OPTIONS="suppressions=$root/tests/fuzz/lsan.supp${LSAN_OPTIONS:+:$LSAN_OPTIONS}"

failed=()
summary=()
for target in "$@"; do
  mkdir -p "$dir/corpus/$target" "$dir/findings/$target"
  inputs=("$dir/corpus/$target" "$root/tests/fuzz/$target/corpus")
  [[ -d "$root/tests/fuzz/$target/crashers" ]] && inputs+=("$root/tests/fuzz/$target/crashers")
  # libhdf5 asks malloc for SIZE_MAX on some corrupt local heaps and reports the NULL it gets as an
  # error (our InputError): let ASan return NULL as glibc does. operator new still aborts.
  asan_options=${ASAN_OPTIONS:-}
  [[ $target == h5_poses ]] && asan_options="allocator_may_return_null=1${asan_options:+:$asan_options}"
  log="$dir/findings/$target/fuzz.log"
  echo "fuzz: $target (at most $runs runs or $seconds s), log $log"
  ASAN_OPTIONS=$asan_options "$dir/fuzz/${target}_fuzz" -runs="$runs" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$dir/findings/$target/" "${inputs[@]}" > "$log" 2>&1
  status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  took=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
  if [[ $status -eq 0 ]]; then
    summary+=("$target: ${execs:-?} executions in ${took:-?} s, no finding")
  else
    summary+=("$target: FINDING (exit $status) after ${execs:-?} executions; see $log and $dir/findings/$target/")
    failed+=("$target")
  fi
done
printf '%s\n' "${summary[@]}"
[[ ${#failed[@]} -eq 0 ]]
