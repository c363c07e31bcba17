#!/usr/bin/env bash
# The main job a new user runs first (`make demo`), on the built-in default scene:
# simulate two drives along a real Boreas route (one to train, one to test), train LightLoc's heads
# (SCG then SCR with RSD) on the shipped scene-agnostic encoder, localize the test drive and print
# the error table and where the trajectories and plots are. About 10 minutes on 2 idle CPU cores.
set -euo pipefail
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
# Demo-sized SCR (more, smaller steps than the released 25 epochs x 256 frames x 256 voxels) so
# that the whole demo fits in minutes on a CPU; docs/training.md lists the full recipe. The encoder
# is a seeded random initialisation at half width: the shipped pre-trained encoder
# (data/encoders/demo-encoder.llt, docs/pretraining.md) is under-trained and measured worse than a
# random one on this scene; pass --encoder to use another.
"$lightloc" train --manifest "$out/scene/manifest.json" --out "$out/model.llt" \
  --random-encoder --widths 16,32,64,128,128,128,128,256,256 \
  --classes 25 --passes 1 --scr-passes 1 --scg-epochs 50 --scg-batch 64 \
  --scr-epochs 80 --frames-per-step 4 --voxels-per-frame 64 --restart
echo
echo "== 4. Localizing drive 2 and scoring it against the ground truth"
"$lightloc" eval --model "$out/model.llt" --manifest "$out/scene/manifest.json" --split test --out "$out/eval"
echo
echo "demo finished in $(( $(date +%s) - start )) s; results in $out/eval"
