#!/usr/bin/env bash
# lavapipe's vector width as `lightloc devices` reports it: by default 512 bits where the CPU has
# AVX-512F (16-lane subgroups), else lavapipe's 256 (8 lanes); LIGHTLOC_LAVAPIPE_WIDTH=256 and the
# user's own LP_NATIVE_VECTOR_WIDTH are obeyed; a value that is not a width exits 2 naming it.
# Usage: lavapipe_width.sh <lightloc>
set -uo pipefail
cli=$1
fail() { echo "FAIL: $*"; exit 1; }
unset LIGHTLOC_LAVAPIPE_WIDTH LP_NATIVE_VECTOR_WIDTH

out=$("$cli" devices) || fail "lightloc devices exited $?"
if grep -qw avx512f /proc/cpuinfo; then
  want_bits=512 want_lanes=16 want_reason="auto: the CPU has AVX-512"
else
  want_bits=256 want_lanes=8 want_reason="auto: the CPU has no AVX-512"
fi
grep -q "lavapipe vector width $want_bits bits ($want_reason)" <<<"$out" || fail "default width: $out"
grep -q "subgroup size $want_lanes," <<<"$out" || fail "default subgroup size is not $want_lanes: $out"

out=$(LIGHTLOC_LAVAPIPE_WIDTH=256 "$cli" devices) || fail "LIGHTLOC_LAVAPIPE_WIDTH=256 exited $?"
grep -q "lavapipe vector width 256 bits (LIGHTLOC_LAVAPIPE_WIDTH=256)" <<<"$out" || fail "256: $out"
grep -q "subgroup size 8," <<<"$out" || fail "256 bits did not give 8 lanes: $out"

out=$(LP_NATIVE_VECTOR_WIDTH=512 LIGHTLOC_LAVAPIPE_WIDTH=256 "$cli" devices) || fail "LP_NATIVE_VECTOR_WIDTH=512 exited $?"
grep -q "lavapipe vector width 512 bits (LP_NATIVE_VECTOR_WIDTH set by the user)" <<<"$out" || fail "user's LP: $out"
grep -q "subgroup size 16," <<<"$out" || fail "the user's 512 bits did not give 16 lanes: $out"

out=$(LIGHTLOC_LAVAPIPE_WIDTH=wide "$cli" devices 2>&1)
rc=$?
[[ $rc -eq 2 ]] || fail "LIGHTLOC_LAVAPIPE_WIDTH=wide exited $rc, not 2: $out"
grep -q "LIGHTLOC_LAVAPIPE_WIDTH='wide'" <<<"$out" || fail "the error does not name the variable: $out"
echo "lavapipe width: default $want_bits bits, overrides obeyed, bad value refused"
