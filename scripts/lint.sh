#!/usr/bin/env bash
# `make lint` (docs/testing.md, "Lint"): clang-format, then clang-tidy.
# Usage: scripts/lint.sh <build dir> <base ref> <changed|all>
#   clang-format --dry-run --Werror (.clang-format) on the C++ files changed against <base ref>
#   (committed, staged or not, and untracked), or on every tracked C++ file with `all`: until the
#   tree is reformatted in one commit, `all` fails on about 1,100 old lines, so the default checks
#   only what a branch touches.
#   clang-tidy (.clang-tidy: its checks, warnings as errors) on every library source (runtime/,
#   ops/, lightloc/), through <build dir>/compile_commands.json. LINT_TIDY=0 skips it;
#   LINT_JOBS (default: nproc) runs that many clang-tidy processes.
# Exit status 1 when either finds something.
set -uo pipefail

build=$1
base=$2
which_files=$3
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
status=0

cxx='\.(cpp|h)$'
if [ "$which_files" = all ]; then
  files=$(git ls-files | grep -E "$cxx")
else
  # Files deleted on the branch are not there to format.
  files=$( { git diff --name-only --diff-filter=d "$(git merge-base "$base" HEAD)"; \
             git ls-files --others --exclude-standard; } | grep -E "$cxx" | sort -u)
fi
if [ -n "$files" ]; then
  count=$(echo "$files" | wc -l)
  # shellcheck disable=SC2086  # one file name per word; the tree has no spaces in C++ file names
  if clang-format --dry-run --Werror $files; then
    echo "lint: clang-format clean on $count file(s) ($which_files)"
  else
    echo "lint: clang-format would change the file(s) above: run clang-format -i on them"
    status=1
  fi
else
  echo "lint: no C++ file changed against $base"
fi

if [ "${LINT_TIDY:-1}" != 0 ]; then
  if [ ! -f "$build/compile_commands.json" ]; then
    echo "lint: $build/compile_commands.json is missing (configure the build first)"
    exit 1
  fi
  sources=$(git ls-files 'runtime/*.cpp' 'ops/*.cpp' 'lightloc/*.cpp')
  count=$(echo "$sources" | wc -l)
  log=$(mktemp)
  # clang-tidy prints the count of (suppressed) warnings of system headers on stderr: noise.
  if echo "$sources" | xargs -P "${LINT_JOBS:-$(nproc)}" -n 4 clang-tidy -p "$build" --quiet > "$log" 2>/dev/null; then
    echo "lint: clang-tidy clean on $count library source(s)"
  else
    cat "$log"
    echo "lint: clang-tidy found the above (checks: .clang-tidy)"
    status=1
  fi
  rm -f "$log"
fi
exit $status
