#!/usr/bin/env bash
# Installs the Debian 12 packages LightLoc-VK needs to build, test and run.
# Idempotent: installs only what is missing, and runs `apt-get update` only when something is.
# Usage: scripts/install-deps.sh [--bench] [--fuzz]   (--bench adds OpenBLAS for the side-by-side PyTorch
# peers, --fuzz clang and libFuzzer for `make fuzz`)
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools spirv-tools
  libeigen3-dev libglm-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libembree-dev libhdf5-dev libnanoflann-dev zlib1g-dev
  # Data-parallel training across ranks (mpirun -np N lightloc train-backbone ...; docs/scale-out.md).
  libopenmpi-dev openmpi-bin
  # The checkpoint converter (tools/convert_checkpoint.py) and its tests.
  python3-torch python3-numpy
)
for option in "$@"; do
  case "$option" in
    # OpenBLAS: without it Debian's torch and numpy fall back to the reference BLAS (3-6 GFLOP/s),
    # and the side-by-side peers would be artificially slow.
    --bench) packages+=(libopenblas0-pthread) ;;
    # make fuzz: clang and its compiler-rt, which holds libFuzzer and the ASan/UBSan runtimes
    # (/usr/lib/llvm-14/lib/clang/14.0.6/lib/linux/libclang_rt.fuzzer-x86_64.a).
    --fuzz) packages+=(clang libclang-rt-14-dev) ;;
    *) echo "install-deps: unknown option $option (known: --bench, --fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
