#!/bin/sh
# simulate -> train -> localize -> eval on a few frames of a short stretch of the default scene,
# with a tiny random encoder: every command must succeed, write its files, and the poses must come
# back in the dataset's world frame (a loose bound: within half the stretch of the truth on average).
# Usage: end_to_end.sh <lightloc binary> <work dir>
set -eu
cli=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
"$cli" simulate --out "$work/scene" --frames 16 --start-m 200 --length-m 120
"$cli" train --manifest "$work/scene/manifest.json" --out "$work/model.llt" --random-encoder \
  --widths 4,6,8,12,12,12,12,16,16 --classes 4 --scg-epochs 10 --scg-batch 8 --scr-epochs 12 \
  --frames-per-step 4 --voxels-per-frame 64 --cache-voxels 256
test -s "$work/model.llt"
test -s "$work/model.llt.log.json"
test ! -e "$work/model.llt.ckpt"
"$cli" localize --model "$work/model.llt" --manifest "$work/scene/manifest.json" --out "$work/loc"
test -s "$work/loc/drive2.kitti.txt"
"$cli" eval --model "$work/model.llt" --manifest "$work/scene/manifest.json" --out "$work/eval"
/usr/bin/python3 - "$work/eval/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
overall = m["metrics"]["overall"]
posed = m["frames"]["overall"]["frames"] - m["frames"]["overall"]["without_pose"]
assert posed > 0, "no frame was localized"
mean = overall["position_m"]["mean"]
print("end-to-end mean position error %.2f m over %d localized frames" % (mean, posed))
assert mean == mean and mean < 60.0, "mean position error %.2f m is not within the loose 60 m bound" % mean
PY
