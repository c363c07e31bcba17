#!/usr/bin/env bash
# Produces the shipped encoder data/encoders/demo-encoder.llt (docs/pretraining.md): simulates the
# 16 short pre-training scenes of data/scenes/pretrain/short-scenes.json (80 m stretches of other
# parts of the Boreas route than the default scene, each with its own seed, sensor and densities)
# and runs `lightloc train-backbone` on them at half width from a He initialisation. Resumable:
# rerun with the same arguments after an interruption and training continues from its last epoch
# checkpoint (a kill loses at most the running epoch).
#   scripts/pretrain-encoder.sh [build dir]
# Environment: LIGHTLOC (the CLI binary), PRETRAIN_OUT (simulated scenes), PRETRAIN_ENCODER (output),
# PRETRAIN_EPOCHS, PRETRAIN_STEPS (steps per epoch, 0: a scene's frames), PRETRAIN_FRAMES (frames
# per scene and step), PRETRAIN_VOXELS (sampled voxels per frame), PRETRAIN_LR (one-cycle peak).
# The defaults take about 90 minutes on two idle CPU cores (lavapipe, 0.5 frames/s, 2,624 frames).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
lightloc=${LIGHTLOC:-$build/bin/lightloc}
out=${PRETRAIN_OUT:-$root/out/pretrain-short}
encoder=${PRETRAIN_ENCODER:-$root/data/encoders/demo-encoder.llt}
epochs=${PRETRAIN_EPOCHS:-4}
steps=${PRETRAIN_STEPS:-0}
frames=${PRETRAIN_FRAMES:-1}
voxels=${PRETRAIN_VOXELS:-2048}
lr=${PRETRAIN_LR:-1e-3}
half_width=16,32,64,128,128,128,128,256,256

manifests=()
for scene in $(python3 "$root/scripts/pretrain-scenes.py" "$out/scenes"); do
  if [[ ! -f "$out/$scene/manifest.json" ]]; then
    echo "== simulating $scene"
    "$lightloc" simulate --scene "$out/scenes/$scene.json" --out "$out/$scene"
  fi
  manifests+=(--scene-manifest "$out/$scene/manifest.json")
done

mkdir -p "$(dirname "$encoder")"
echo "== train-backbone -> $encoder"
time "$lightloc" train-backbone "${manifests[@]}" --out "$encoder" --widths "$half_width" --encoder-init he \
  --epochs "$epochs" --frames-per-step "$frames" --steps-per-epoch "$steps" --voxels-per-frame "$voxels" \
  --max-lr "$lr" --seed 1 --resume
# The run is complete: its checkpoint (encoder + heads + optimizer state) is no longer needed.
rm -f "$encoder.checkpoint"
