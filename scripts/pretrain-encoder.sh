#!/usr/bin/env bash
# Produces the demo encoder data/encoders/demo-encoder.llt (docs/pretraining.md): simulates the
# three pre-training scenes of data/scenes/pretrain/ (never the default scene's street) and runs
# `lightloc train-backbone` on them at half width. Resumable: rerun with the same arguments after
# an interruption and training continues from its last epoch checkpoint.
#   scripts/pretrain-encoder.sh [build dir]
# Environment: LIGHTLOC (the CLI binary), PRETRAIN_OUT (simulated scenes), PRETRAIN_ENCODER (output),
# PRETRAIN_EPOCHS, PRETRAIN_STEPS (steps per epoch), PRETRAIN_FRAMES (frames per scene and step),
# PRETRAIN_LR (one-cycle peak). The defaults fit ~40 minutes on two shared CPU cores (lavapipe).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
lightloc=${LIGHTLOC:-$build/bin/lightloc}
out=${PRETRAIN_OUT:-$root/out/pretrain}
encoder=${PRETRAIN_ENCODER:-$root/data/encoders/demo-encoder.llt}
epochs=${PRETRAIN_EPOCHS:-9}
steps=${PRETRAIN_STEPS:-20}
frames=${PRETRAIN_FRAMES:-2}
lr=${PRETRAIN_LR:-2e-3}
half_width=16,32,64,128,128,128,128,256,256

manifests=()
for scene in boreas-a boreas-b boreas-c; do
  if [[ ! -f "$out/$scene/manifest.json" ]]; then
    echo "== simulating $scene"
    "$lightloc" simulate --scene "$root/data/scenes/pretrain/$scene.json" --out "$out/$scene"
  fi
  manifests+=(--scene-manifest "$out/$scene/manifest.json")
done

mkdir -p "$(dirname "$encoder")"
echo "== train-backbone -> $encoder"
time "$lightloc" train-backbone "${manifests[@]}" --out "$encoder" --widths "$half_width" \
  --epochs "$epochs" --frames-per-step "$frames" --steps-per-epoch "$steps" --max-lr "$lr" --resume
# The run is complete: its checkpoint (encoder + heads + optimizer state, ~90 MB) is no longer needed.
rm -f "$encoder.checkpoint"
