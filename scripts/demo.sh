#!/usr/bin/env bash
# The main job a new user runs first (`make demo`), on the built-in default scene.
# Today: devices -> simulate the default scene (two drives along a real Boreas route) ->
# inspect the dataset -> GEMM figures. Training and localization join as they land (see README).
set -euo pipefail
build=${1:-build}
out=${LIGHTLOC_DEMO_OUT:-out/demo}
echo "== 1. Vulkan devices"
"$build/bin/lightloc" devices
echo
echo "== 2. Simulating the default scene into $out/scene"
"$build/bin/lightloc" simulate --out "$out/scene"
echo
echo "== 3. The dataset"
"$build/bin/lightloc" dataset "$out/scene/manifest.json"
echo
echo "== 4. GEMM on the chosen device next to Eigen on the CPU"
"$build/bin/lightloc-bench" gemm --quick
