#!/usr/bin/env bash
# Real data: train on frames 0-119 of the BALM real-world Ouster OS0-64 sequence
# (../shared/data/balm-realworld-ouster, split in data/balm.json) and evaluate on frames 120-176.
# Usage: scripts/balm.sh [build-dir]   (results in out/balm/eval; the README records them)
# The settings were chosen on data/balm-val.json (frames 0-84 train, 85-119 validate), never on
# the test frames (docs/training.md, "A sensor that turns"): the scene memory, the encoder passes
# turned to any heading (a hand-held sensor faces every way), and the scene map for refinement.
set -euo pipefail
build=${1:-build}
out=${LIGHTLOC_BALM_OUT:-out/balm}
lightloc="$build/bin/lightloc"
mkdir -p "$out"
"$lightloc" dataset data/balm.json
"$lightloc" train --manifest data/balm.json --out "$out/model.llt" --random-encoder --widths 16,32,64,128,128,128,128,256,256 \
  --encoder-init he --calibration-frames 16 --classes 10 --scg-epochs 50 --scg-batch 32 \
  --regressor memory --memory-dims 64 --cache-voxels 512 --passes 8 --scr-passes 8 \
  --augment-yaw 180 --augment-yaw-probability 1 --map-voxel 0.5 --restart
"$lightloc" eval --model "$out/model.llt" --manifest data/balm.json --split test --out "$out/eval"
