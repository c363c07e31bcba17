#!/usr/bin/env bash
# The first run of LightLoc-VK on a machine with a real Vulkan GPU (NVIDIA, AMD, Intel), in one
# go (docs/testing.md, "GPU check"): installs what is missing, builds, lists the devices, runs the
# GPU-labelled tests on the chosen device with the validation layer and then with synchronization
# validation, reruns the determinism tests, and prints the figures the speed issue asks for: GEMM
# GFLOP/s and the sparse convolutions per layer, both for the subgroup and the tiled kernel family
# side by side, the regression-head step, and ms/frame per stage at full and half width. About 10
# minutes on a GPU. Without a GPU it runs on lavapipe; --quick then keeps to a smaller budget (a
# subset of the tests, short benchmarks).
#
# Usage: scripts/gpu-check.sh [--quick] [--build-dir DIR] [--out DIR]
#   LIGHTLOC_DEVICE=<index|name substring> picks the device (`lightloc devices` lists them);
#   JOBS sets the build and test parallelism (default: all cores).
# Everything printed is also written to <out>/ (default gpu-check/): devices.txt, tests.txt,
# sync-validation.txt, determinism.txt, gemm.txt, gemm-sweep-tiled.txt (GPUs), heads.txt, sparse.txt,
# inference.txt, summary.txt.
# Exit status: 0 when every test passed, 1 otherwise (the benchmarks still run).
set -uo pipefail

root=$(cd "$(dirname "$0")/.." && pwd)
quick=0
build="$root/build"
out="$root/gpu-check"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) quick=1 ;;
    --build-dir) build=$(realpath -m "$2"); shift ;;
    --out) out=$(realpath -m "$2"); shift ;;
    -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "gpu-check: unknown argument '$1' (see --help)" >&2; exit 2 ;;
  esac
  shift
done
jobs=${JOBS:-$(nproc)}
mkdir -p "$out"
start=$(date +%s)
failed=0
log() { echo "[gpu-check +$(( $(date +%s) - start )) s] $*" | tee -a "$out/summary.txt"; }
: > "$out/summary.txt"

log "install what is missing (scripts/install-deps.sh --bench)"
bash "$root/scripts/install-deps.sh" --bench || { log "installing the packages failed"; exit 2; }

log "build ($build, $jobs jobs)"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release > "$out/configure.txt" 2>&1 ||
  { cat "$out/configure.txt"; log "configure failed"; exit 2; }
cmake --build "$build" -j"$jobs" > "$out/build.txt" 2>&1 || { tail -40 "$out/build.txt"; log "build failed"; exit 2; }

"$build/bin/lightloc" devices | tee "$out/devices.txt"
device=$(sed -n 's/^\* \[[0-9]*\] //p' "$out/devices.txt" | head -1)
log "device: ${device:-none}"
cpu_device=0
if grep -A1 '^\*' "$out/devices.txt" | grep -q "type cpu"; then
  cpu_device=1
  log "the chosen device is a CPU (lavapipe): the figures below are not a GPU's"
fi

# The tests: the whole gpu label (a subset with --quick), validation on (ctest sets it per test).
subset=()
[[ $quick -eq 1 ]] && subset=(-R "Gemm|SparseConv|MapPreparation|Stream|SubmitCount|Localizer|Encoder")
log "GPU-labelled tests${subset:+ (quick subset)} with the validation layer"
(cd "$build" && ctest -L gpu "${subset[@]}" -j"$jobs" --timeout 900 --output-on-failure) > "$out/tests.txt" 2>&1 || failed=1
grep -E "tests passed|tests failed" "$out/tests.txt" | tee -a "$out/summary.txt"

log "the same with synchronization validation (hazards lavapipe forgives)"
(cd "$build" && LIGHTLOC_SYNC_VALIDATION=1 ctest -L gpu -R "Gemm|SparseConv|MapPreparation|Stream|SyncValidation|ScrStep" \
  -j"$jobs" --timeout 900 --output-on-failure) > "$out/sync-validation.txt" 2>&1 || failed=1
grep -E "tests passed|tests failed" "$out/sync-validation.txt" | tee -a "$out/summary.txt"

log "determinism: the rerun tests, twice over"
(cd "$build" && ctest -L gpu -R "Determinis|BitIdentical|Reruns|Repeated" --repeat until-fail:2 -j"$jobs" \
  --timeout 900 --output-on-failure) > "$out/determinism.txt" 2>&1 || failed=1
grep -E "tests passed|tests failed" "$out/determinism.txt" | tee -a "$out/summary.txt"

bench="$build/bin/lightloc-bench"
run_bench() {  # name, then the benchmark's arguments
  local name=$1
  shift
  log "lightloc-bench $*"
  "$bench" "$@" 2>&1 | tee "$out/$name.txt" || log "lightloc-bench $1 failed"
}
# The GEMM and the sparse convolutions run both kernel families side by side (the lavapipe-tuned
# subgroup kernels and the tiled GPU kernels, docs/architecture.md), with their ratio. On lavapipe
# the tiled family is 30-60x slower, so --quick skips it there (the tests cover its correctness).
if [[ $quick -eq 1 ]]; then
  if [[ $cpu_device -eq 1 ]]; then
    run_bench gemm gemm --quick --seconds 0.3 --kernels subgroup
    log "tiled family on lavapipe: correctness is in the tests (GemmTiledTest, SparseConvTiledTest, *.tiled_env)"
  else
    run_bench gemm gemm --quick --seconds 0.3
  fi
  run_bench heads heads --rows 8192 --steps 1 --no-peer
  run_bench inference inference --half-width --frames 2
else
  run_bench gemm gemm --seconds 0.5 --kernels both
  [[ $cpu_device -eq 0 ]] && run_bench gemm-sweep-tiled gemm --sweep --kernels tiled --seconds 0.6
  run_bench heads heads --steps 2
  run_bench sparse sparse --seconds 0.3 --export "" --kernels both
  run_bench inference inference --frames 8
  run_bench inference-half inference --half-width --frames 8
fi

log "done in $(( $(date +%s) - start )) s; tests $([[ $failed -eq 0 ]] && echo passed || echo FAILED); figures in $out/"
exit $failed
