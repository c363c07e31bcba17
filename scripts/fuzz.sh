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
  # libhdf5 1.10.8 (Debian 12) itself dies on some corrupt files (a SEGV inside H5* code, or a
  # multi-GB malloc sized by a corrupt heap; docs/testing.md, "Findings"), which the public reader
  # contains in a child process. That target keeps fuzzing past crashes (libFuzzer's fork mode) and
  # every crash, OOM and timeout is triaged after the run: a SEGV or an out-of-memory malloc whose
  # first non-runtime frame is libhdf5's, or libhdf5 reading past a buffer libhdf5 allocated, counts
  # as contained; anything else (a write, our frame, our buffer) as a finding.
  extra=()
  [[ $target == h5_poses ]] && extra=(-fork=1 -ignore_crashes=1 -ignore_ooms=0)
  log="$dir/findings/$target/fuzz.log"
  echo "fuzz: $target (at most $runs runs or $seconds s), log $log"
  started=$(date +%s)
  ASAN_OPTIONS=$asan_options "$dir/fuzz/${target}_fuzz" -runs="$runs" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 \
    -print_final_stats=1 -artifact_prefix="$dir/findings/$target/" "${extra[@]}" "${inputs[@]}" > "$log" 2>&1
  status=$?
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  took=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -1)
  contained=""
  if [[ ${#extra[@]} -gt 0 ]]; then
    # Fork mode prints "#<executions>: cov: ..." progress lines instead of the final stats.
    execs=$(grep -oE '^#[0-9]+' "$log" | tail -1 | tr -d '#')
    took=$(( $(date +%s) - started ))
    libhdf5=0
    ours=0
    for crash in "$dir/findings/$target"/{crash,oom,timeout,leak}-*; do
      [[ -e $crash ]] || continue
      report=$(ASAN_OPTIONS=$asan_options timeout 120 "$dir/fuzz/${target}_fuzz" -rss_limit_mb=2048 "$crash" 2>&1)
      # The first frame of the failing access, and of the allocation it overran, that is not the
      # sanitizers', libFuzzer's, libc's memcpy or an allocator's.
      first_frame() {
        grep -E '^ +#[0-9]+ ' | grep -m1 -vE '__sanitizer|__asan|__lsan|__ubsan|fuzzer::|sysdeps/|/libc\.so|in (malloc|calloc|realloc|operator new|__interceptor_[a-z_]+|__mem(cpy|move)[a-z_]*) '
      }
      top=$(sed -n '/ERROR:/,/^$/p' <<<"$report" | first_frame)
      alloc=$(sed -n '/allocated by/,/^$/p' <<<"$report" | first_frame)
      in_hdf5() { grep -qE ' in H5[A-Za-z0-9_]+ |libhdf5' <<<"$1"; }
      if { grep -qE 'SEGV on unknown address|out-of-memory \(malloc' <<<"$report" && in_hdf5 "$top"; } ||
         { grep -q 'heap-buffer-overflow' <<<"$report" && grep -q 'READ of size' <<<"$report" &&
           in_hdf5 "$top" && in_hdf5 "$alloc"; }; then
        libhdf5=$((libhdf5 + 1))  # a SEGV, an OOM or an over-read of its own buffer, all inside libhdf5
      else
        ours=$((ours + 1))
        echo "fuzz: $target finding $crash: ${top:-no ASan report}"
      fi
    done
    status=$(( ours > 0 ? 1 : 0 ))
    contained=" ($libhdf5 inputs libhdf5 itself crashes on, contained by the child-process reader)"
  fi
  if [[ $status -eq 0 ]]; then
    summary+=("$target: ${execs:-?} executions in ${took:-?} s, no finding$contained")
  else
    summary+=("$target: FINDING (exit $status) after ${execs:-?} executions; see $log and $dir/findings/$target/")
    failed+=("$target")
  fi
done
printf '%s\n' "${summary[@]}"
[[ ${#failed[@]} -eq 0 ]]
