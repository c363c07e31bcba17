#!/bin/sh
# The training commands under mpirun (label mpi): `mpirun -np 2 lightloc train-backbone` and
# `lightloc train` with --deterministic-reduce write the same weights as one process, rank 0 alone
# writes the outputs, a run started by 2 ranks resumes in one, and a rank that fails ends the job
# with the error's message.
# Usage: mpi_cli.sh <lightloc binary> <work dir> <mpiexec>
set -eu
cli=$1
work=$2
mpiexec=$3
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
mpi2() { "$mpiexec" -n 2 --bind-to core "$@"; }
rm -rf "$work"
mkdir -p "$work"
"$cli" simulate --out "$work/scene" --frames 12 --start-m 200 --length-m 100 > /dev/null
widths=4,6,8,12,12,12,12,16,16
backbone="train-backbone --scene-manifest $work/scene/manifest.json --widths $widths --epochs 2 --steps-per-epoch 2 --frames-per-step 3 --voxels-per-frame 64 --deterministic-reduce"

# Same tensors, byte for byte (the metadata holds timings and may differ).
same_tensors() {
  /usr/bin/python3 - "$1" "$2" "$(dirname "$0")/../../tools" <<'PY'
import sys
sys.path.insert(0, sys.argv[3])
import tensor_file
_, a = tensor_file.read(sys.argv[1])
_, b = tensor_file.read(sys.argv[2])
assert list(a) == list(b), "tensor names differ"
for name in a:
    assert a[name].tobytes() == b[name].tobytes(), name + " differs"
print("%s = %s: %d tensors, bit-identical" % (sys.argv[1], sys.argv[2], len(a)))
PY
}

# Pre-training: 2 ranks, 1 process, and 2 ranks stopped after epoch 1 then resumed alone.
out=$(mpi2 "$cli" $backbone --out "$work/bb2.llt" 2>&1)
printf '%s\n' "$out" | grep -q "rank 1 of 2 (local 1 of 2) on llvmpipe"
printf '%s\n' "$out" | grep -q "split over 2 ranks (deterministic reduction)"
test "$(printf '%s\n' "$out" | grep -c "^wrote ")" -eq 1  # one rank writes and says so
printf '%s\n' "$out" | grep "last step on rank 0"
"$cli" $backbone --out "$work/bb1.llt" > /dev/null 2>&1
same_tensors "$work/bb1.llt" "$work/bb2.llt"
! ls "$work" | grep -q '\.tmp'  # no temporary left by either rank
/usr/bin/python3 -c "import json,sys; assert len(json.load(open(sys.argv[1]))['epochs']) == 2" "$work/bb2.log.json"
# Killed after its first epoch's checkpoint (2 ranks), resumed by one process: the same weights.
mpi2 "$cli" $backbone --out "$work/resumed.llt" > "$work/killed.log" 2>&1 &
job=$!
while [ ! -e "$work/resumed.llt.checkpoint" ] && kill -0 $job 2> /dev/null; do sleep 0.05; done
kill $job 2> /dev/null || true
wait $job || true
out=$("$cli" $backbone --out "$work/resumed.llt" --resume 2>&1)
printf '%s\n' "$out" | grep "resumed from"
same_tensors "$work/bb1.llt" "$work/resumed.llt"

# Scene training: SCR split over 2 ranks.
train="train --manifest $work/scene/manifest.json --random-encoder --widths $widths --classes 4 --scg-epochs 3 --scg-batch 8 --scr-epochs 12 --frames-per-step 6 --voxels-per-frame 32 --cache-voxels 128 --map-voxel 0 --deterministic-reduce"
out=$(mpi2 "$cli" $train --out "$work/m2.llt" 2>&1)
printf '%s\n' "$out" | grep -q "SCR over 2 ranks"
"$cli" $train --out "$work/m1.llt" > /dev/null 2>&1
same_tensors "$work/m1.llt" "$work/m2.llt"
test ! -e "$work/m2.llt.ckpt"

# A rank that fails ends the whole job, non-zero, with its message.
set +e
out=$(LIGHTLOC_DEVICE=no-such-gpu "$mpiexec" -n 2 -x LIGHTLOC_DEVICE "$cli" $backbone --out "$work/x.llt" 2>&1)
rc=$?
set -e
printf '%s\n' "$out" | tail -3
test $rc -ne 0
printf '%s\n' "$out" | grep -q "lightloc (rank [01]): error: LIGHTLOC_DEVICE=no-such-gpu"
echo "mpi cli: all checks passed"
