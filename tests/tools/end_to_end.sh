#!/bin/sh
# simulate -> train -> localize -> eval on a few frames of a short stretch of the default scene,
# with a tiny random encoder: every command must succeed and write its files, every frame is
# counted with both baselines beside it, and the oracle (ground-truth scene coordinates through the
# same path) is exact for both solvers and for a model trained with --flip-z.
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
# Every frame counted, and both baselines scored on the same frames.
/usr/bin/python3 - "$work/eval/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
overall = m["metrics"]["overall"]
frames = m["frames"]["overall"]["frames"]
assert overall["frames"] == frames == overall["posed"] + overall["failures"], overall
for name in ("class_centre", "training_mean"):
    b = m["baselines"][name]["overall"]
    assert b["frames"] == frames and b["failures"] == 0, (name, b)
    assert b["position_m"]["mean"] == b["position_m"]["mean"], name
print("model %.2f m (%d of %d frames posed); class_centre %.2f m; training_mean %.2f m" % (
    overall["position_m"]["mean"] or -1, overall["posed"], frames,
    m["baselines"]["class_centre"]["overall"]["position_m"]["mean"],
    m["baselines"]["training_mean"]["overall"]["position_m"]["mean"]))
PY
# The oracle (true scene coordinates through the same path) must be exact on every frame: a
# broken voxelization, pooling, mean handling, solver or metric fails here.
oracle_exact() {  # <metrics.json> <what>
  /usr/bin/python3 - "$1" "$2" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
o = m["metrics"]["overall"]
assert m["oracle"]["outlier_fraction"] == 0.0
assert o["failures"] == 0 and o["posed"] == o["frames"] > 0, o
pos, rot = o["position_m"]["mean"], o["orientation_deg"]["mean"]
print("%s oracle: %.5f m / %.5f deg over %d frames" % (sys.argv[2], pos, rot, o["frames"]))
assert pos < 0.01 and rot < 0.01, "%s oracle is not exact: %.4f m / %.4f deg" % (sys.argv[2], pos, rot)
PY
}
"$cli" eval --model "$work/model.llt" --manifest "$work/scene/manifest.json" --oracle --out "$work/oracle"
oracle_exact "$work/oracle/metrics.json" "sc2pcr"
"$cli" eval --model "$work/model.llt" --manifest "$work/scene/manifest.json" --oracle --solver ransac --out "$work/oracle_ransac"
oracle_exact "$work/oracle_ransac/metrics.json" "ransac"
# The --flip-z training targets must pair with the flipped LiDAR side by a rotation (released
# w = R p_flipped + t): a model trained with --flip-z gives an exact oracle too.
"$cli" train --manifest "$work/scene/manifest.json" --out "$work/flip.llt" --random-encoder --flip-z \
  --widths 4,6,8,12,12,12,12,16,16 --classes 4 --scg-epochs 1 --scg-batch 8 --scr-epochs 1 --no-rsd \
  --frames-per-step 4 --voxels-per-frame 16 --cache-voxels 64
"$cli" eval --model "$work/flip.llt" --manifest "$work/scene/manifest.json" --oracle --out "$work/oracle_flip"
oracle_exact "$work/oracle_flip/metrics.json" "flip-z sc2pcr"
"$cli" eval --model "$work/flip.llt" --manifest "$work/scene/manifest.json" --oracle --solver ransac --out "$work/oracle_flip_ransac"
oracle_exact "$work/oracle_flip_ransac/metrics.json" "flip-z ransac"
# The scene memory through the CLI: trains without SCR steps, localizes every frame it can, and
# is scored with its baselines like any model.
"$cli" train --manifest "$work/scene/manifest.json" --out "$work/memory.llt" --random-encoder --encoder-init he \
  --widths 4,6,8,12,12,12,12,16,16 --classes 4 --scg-epochs 2 --scg-batch 8 --regressor memory --cache-voxels 64 \
  | grep -q "scene memory: [0-9]* voxels"
"$cli" eval --model "$work/memory.llt" --manifest "$work/scene/manifest.json" --out "$work/memory_eval"
/usr/bin/python3 - "$work/memory_eval/metrics.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
assert m["metrics"]["overall"]["frames"] == m["frames"]["overall"]["frames"] > 0
assert "class_centre" in m["baselines"]
PY
