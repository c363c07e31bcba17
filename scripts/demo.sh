#!/usr/bin/env bash
# The main job a new user runs first (`make demo`), on the built-in default scene:
# simulate two drives along a real Boreas route (one to train, one to test), train LightLoc's heads
# (SCG, then the scene memory) on the shipped frozen pre-trained encoder, localize the test drive and
# print the error table with its baselines and where the trajectories and plots are. About 10
# minutes on 2 CPU cores.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-build}
out=${LIGHTLOC_DEMO_OUT:-out/demo}
lightloc="$build/bin/lightloc"
start=$(date +%s)

echo "== 1. Vulkan devices"
"$lightloc" devices
echo
echo "== 2. Simulating the default scene into $out/scene"
"$lightloc" simulate --out "$out/scene"
echo
echo "== 3. Training on drive 1 (model: $out/model.llt)"
# The encoder is the shipped pre-trained one (data/encoders/demo-encoder.llt: half width, 16 short
# simulated scenes, docs/pretraining.md); against the seeded He random encoder it halves the
# unrefined error and makes the classifier's centres 5x closer (measured there). The regressor is
# the scene memory (docs/training.md, "The scene memory"): it memorises the training voxels'
# descriptors and world coordinates, where the released MLP regressor, trained for what a CPU does
# in minutes, learns nothing beyond one offset per frame (measured: README, Results). Pass
# --regressor mlp for the released recipe.
"$lightloc" train --manifest "$out/scene/manifest.json" --out "$out/model.llt" \
  --encoder "$root/data/encoders/demo-encoder.llt" \
  --classes 25 --passes 1 --scr-passes 1 --scg-epochs 50 --scg-batch 64 \
  --regressor memory --memory-dims 64 --cache-voxels 256 --restart
echo
echo "== 4. Localizing drive 2 and scoring it against the ground truth"
"$lightloc" eval --model "$out/model.llt" --manifest "$out/scene/manifest.json" --split test --out "$out/eval"
echo
echo "demo finished in $(( $(date +%s) - start )) s; results in $out/eval"
