#!/usr/bin/env bash
# `make lint` (docs/testing.md, "Lint"): clang-format, then clang-tidy.
# Usage: scripts/lint.sh <build dir> <base ref> <changed|all>
#   clang-format (.clang-format): with `all` (make lint's default), on every tracked C++ file; with
#   `changed`, on the lines changed against <base ref> (committed, staged or not; clang-format-diff)
#   and on untracked C++ files.
#   clang-tidy (.clang-tidy: its checks, warnings as errors) on every library source (runtime/,
#   ops/, lightloc/), through <build dir>/compile_commands.json (for a unity build, that of
#   <build dir>/file-by-file, configured file by file). LINT_TIDY=0 skips it;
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
  # shellcheck disable=SC2086  # one file name per word; the tree has no spaces in C++ file names
  if clang-format --dry-run --Werror $files; then
    echo "lint: clang-format clean on $(echo "$files" | wc -l) file(s)"
  else
    echo "lint: clang-format would change the file(s) above"
    status=1
  fi
else
  changes=$(git diff -U0 --no-color --diff-filter=d "$(git merge-base "$base" HEAD)" -- '*.cpp' '*.h' \
            | clang-format-diff -p1)
  new_files=$(git ls-files --others --exclude-standard | grep -E "$cxx")
  if [ -n "$new_files" ]; then
    # shellcheck disable=SC2086
    changes+=$(clang-format --dry-run $new_files 2>&1)
  fi
  if [ -z "$changes" ]; then
    echo "lint: clang-format clean on the lines changed against $base"
  else
    printf '%s\n' "$changes"
    echo "lint: clang-format would change the above (clang-format-diff -p1 -i applies it to the changed lines)"
    status=1
  fi
fi

if [ "${LINT_TIDY:-1}" != 0 ]; then
  if [ ! -f "$build/compile_commands.json" ]; then
    echo "lint: $build/compile_commands.json is missing (configure the build first)"
    exit 1
  fi
  # clang-tidy looks each source up in the compilation database; a unity build's lists only its
  # batches (docs/building.md), so a file-by-file configuration beside it provides the entries.
  db=$build
  if grep -q '/Unity/unity_' "$build/compile_commands.json"; then
    db=$build/file-by-file
    if ! cmake -S "$root" -B "$db" -DLIGHTLOC_UNITY_BUILD=OFF -DCMAKE_BUILD_TYPE=Release > "$db.log" 2>&1; then
      cat "$db.log"
      echo "lint: configuring $db (file by file, for clang-tidy) failed"
      exit 1
    fi
  fi
  sources=$(git ls-files 'runtime/*.cpp' 'ops/*.cpp' 'lightloc/*.cpp')
  count=$(echo "$sources" | wc -l)
  log=$(mktemp)
  # clang-tidy prints the count of (suppressed) warnings of system headers on stderr: noise.
  if echo "$sources" | xargs -P "${LINT_JOBS:-$(nproc)}" -n 4 clang-tidy -p "$db" --quiet > "$log" 2>/dev/null; then
    echo "lint: clang-tidy clean on $count library source(s)"
  else
    cat "$log"
    echo "lint: clang-tidy found the above (checks: .clang-tidy)"
    status=1
  fi
  rm -f "$log"
fi
exit $status
