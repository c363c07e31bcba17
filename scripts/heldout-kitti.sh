#!/usr/bin/env bash
# A scene the demo's settings were never tuned on: KITTI odometry 00's route (camera-frame poses,
# ../shared/data/kitti-odometry-gt-poses), stretch 1,000-1,800 m, a 64-beam sensor at 10 Hz,
# world seed 11, test drive 0.4 m to the right. Trains and scores with `make demo`'s settings.
# Usage: scripts/heldout-kitti.sh [build-dir]
set -euo pipefail
build=${1:-build}
out=${LIGHTLOC_HELDOUT_OUT:-out/heldout-kitti}
kitti=${LIGHTLOC_SHARED_DATA:-../shared/data}/kitti-odometry-gt-poses
lightloc="$build/bin/lightloc"
[[ -f "$kitti/00.txt" ]] || { echo "heldout-kitti: $kitti/00.txt not found (set LIGHTLOC_SHARED_DATA)" >&2; exit 2; }
mkdir -p "$out/kitti"
cp "$kitti/00.txt" "$kitti/00_times.txt" "$out/kitti/"
python3 - "$out/scene.json" data/scenes/default.json <<'PY'
import json, sys
scene = json.load(open(sys.argv[2]))
route = {"file": "kitti/00.txt", "format": "kitti", "up_axis": "-y", "times_file": "kitti/00_times.txt", "height_m": 1.65}
scene.update(name="kitti-00-heldout", seed=11, stretch={"start_m": 1000, "length_m": 800},
             sensor={"model": "hdl64", "rate_hz": 10, "height_m": 1.73})
scene["drives"][0]["route"] = dict(route)
scene["drives"][1]["route"] = dict(route)
scene["drives"][1]["lateral_offset_m"] = -0.4
json.dump(scene, open(sys.argv[1], "w"), indent=1)
PY
"$lightloc" simulate --scene "$out/scene.json" --out "$out/data"
"$lightloc" train --manifest "$out/data/manifest.json" --out "$out/model.llt" \
  --random-encoder --widths 16,32,64,128,128,128,128,256,256 --encoder-init he --calibration-frames 16 \
  --classes 25 --passes 1 --scr-passes 1 --scg-epochs 50 --scg-batch 64 \
  --regressor memory --memory-dims 64 --cache-voxels 256 --restart
"$lightloc" eval --model "$out/model.llt" --manifest "$out/data/manifest.json" --split test --out "$out/eval"
