#!/usr/bin/env bash
# Real data: train on frames 0-119 of the BALM real-world Ouster OS0-64 sequence
# (../shared/data/balm-realworld-ouster, split in data/balm.json) and evaluate on frames 120-176.
# Usage: scripts/balm.sh [build-dir]   (results in out/balm/eval; the README records them)
set -euo pipefail
build=${1:-build}
out=${LIGHTLOC_BALM_OUT:-out/balm}
lightloc="$build/bin/lightloc"
mkdir -p "$out"
"$lightloc" dataset data/balm.json
"$lightloc" train --manifest data/balm.json --out "$out/model.llt" --random-encoder --widths 16,32,64,128,128,128,128,256,256 \
  --classes 10 --passes 2 --scr-passes 2 --scg-epochs 50 --scg-batch 32 \
  --scr-epochs 100 --frames-per-step 4 --voxels-per-frame 128 --restart
"$lightloc" eval --model "$out/model.llt" --manifest data/balm.json --split test --out "$out/eval"
