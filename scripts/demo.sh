#!/usr/bin/env bash
# The main job a new user runs first (`make demo`). Until the localization pipeline lands it
# shows the devices and the GEMM figures; it grows into simulate -> train -> localize -> eval.
set -euo pipefail
build=${1:-build}
echo "== Vulkan devices"
"$build/bin/lightloc" devices
echo
echo "== GEMM on the chosen device vs Eigen on the CPU"
"$build/bin/lightloc-bench" gemm --quick
