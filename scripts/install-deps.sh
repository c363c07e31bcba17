#!/usr/bin/env bash
# Installs the Debian 12 packages LightLoc-VK needs to build, test and run.
# Idempotent: installs only what is missing, and runs `apt-get update` only when something is.
# Usage: scripts/install-deps.sh [--bench]   (--bench adds OpenBLAS for the side-by-side PyTorch peers)
set -euo pipefail

packages=(
  build-essential cmake pkg-config
  libvulkan-dev mesa-vulkan-drivers vulkan-validationlayers vulkan-tools
  glslang-tools spirv-tools
  libeigen3-dev libglm-dev libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libembree-dev libhdf5-dev libnanoflann-dev zlib1g-dev
  # The checkpoint converter (tools/convert_checkpoint.py) and its tests.
  python3-torch python3-numpy
)
if [[ "${1:-}" == "--bench" ]]; then
  # OpenBLAS: without it Debian's torch and numpy fall back to the reference BLAS (3-6 GFLOP/s),
  # and the side-by-side peers would be artificially slow.
  packages+=(libopenblas0-pthread)
fi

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
