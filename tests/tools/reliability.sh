#!/bin/sh
# Issue 18 through the CLI, on a few simulated frames and a tiny model made once by the `setup`
# case (a ctest fixture): a distant point or a broken scan does not end `eval`, `dataset` flags
# far points and absurd poses, `train` refuses an --out that is a folder before any encoder pass,
# and a `train` killed while writing (SIGXFSZ) leaves no temporary behind after the next run.
# Usage: reliability.sh <lightloc binary> <work dir> <case>
set -eu
cli=$1
work=$2
case=$3
tiny="--random-encoder --widths 4,6,8,12,12,12,12,16,16 --classes 4 --scg-epochs 1 --scg-batch 8 --scr-epochs 1
  --no-rsd --frames-per-step 4 --voxels-per-frame 16 --cache-voxels 64 --passes 1 --scr-passes 1"

# A copy of the simulated scene whose scans and poses a case may damage.
copy_scene() {  # <dest>
  rm -rf "$1"
  cp -r "$work/scene" "$1"
}
scan_of() {  # <scene> <drive> <frame>: the path of that frame's scan
  ls "$1/$2"/velodyne/*.bin | sed -n "$(($3 + 1))p"
}
# Appends finite points far outside the voxel grid (9,000 m and 1e30 m) to a KITTI scan.
add_far_points() {  # <scan.bin>
  /usr/bin/python3 -c "import struct,sys; open(sys.argv[1],'ab').write(struct.pack('<8f', 9000,0,0,0, 0,1e30,0,0))" "$1"
}
fail() {
  echo "FAIL: $*" >&2
  exit 1
}

case $case in
setup)
  rm -rf "$work"
  mkdir -p "$work"
  "$cli" simulate --out "$work/scene" --frames 10 --start-m 200 --length-m 120 >/dev/null
  # shellcheck disable=SC2086
  "$cli" train --manifest "$work/scene/manifest.json" --out "$work/model.llt" $tiny >/dev/null
  test -s "$work/model.llt"
  ;;
eval_goes_on)
  # One far point in frame 0, an unreadable (empty) scan in frame 5: eval finishes, exit 0, the
  # warning names the file and count, and the broken frame is a failure in frames.csv.
  copy_scene "$work/eval_goes_on"
  drive=drive2  # the simulated scene's test drive
  add_far_points "$(scan_of "$work/eval_goes_on" "$drive" 0)"
  : >"$(scan_of "$work/eval_goes_on" "$drive" 5)"
  out=$("$cli" eval --model "$work/model.llt" --manifest "$work/eval_goes_on/manifest.json" \
    --out "$work/eval_goes_on/eval" 2>&1) || fail "eval exited $?: $out"
  printf '%s\n' "$out" | grep -q "000000.bin: dropped 2 points farther than 1000 m" || fail "no far-point warning: $out"
  grep -rq "unreadable" "$work/eval_goes_on/eval" || fail "the broken frame is not recorded as a failure"
  ;;
dataset_flags)
  copy_scene "$work/dataset_flags"
  drive=drive1  # the simulated scene's training drive
  add_far_points "$(scan_of "$work/dataset_flags" "$drive" 0)"
  out=$("$cli" dataset "$work/dataset_flags/manifest.json" 2>&1) || fail "dataset exited $?: $out"
  printf '%s\n' "$out" | grep -qE "far +2 points beyond 1000 m" || fail "far points not flagged: $out"
  # A 1e300 translation: refused by the reader with file and line (exit 2).
  poses=$(ls "$work/dataset_flags/$drive"/*poses*.txt 2>/dev/null | head -1)
  test -n "$poses" || poses=$(ls "$work/dataset_flags/$drive"/*.txt | head -1)
  sed -i '2s/^\([^ ]* [^ ]* [^ ]*\) [^ ]*/\1 1e300/' "$poses"
  set +e
  out=$("$cli" dataset "$work/dataset_flags/manifest.json" 2>&1)
  rc=$?
  set -e
  test $rc -eq 2 || fail "a 1e300 pose gave exit $rc: $out"
  printf '%s\n' "$out" | grep -q "$(basename "$poses"):2: translation" || fail "the pose error names no file:line: $out"
  ;;
out_is_folder)
  # Refused at once (exit 2), before any encoder pass, leaving no temporary file.
  rm -rf "$work/out_is_folder"
  mkdir -p "$work/out_is_folder/m.llt"
  set +e
  # shellcheck disable=SC2086
  out=$("$cli" train --manifest "$work/scene/manifest.json" --out "$work/out_is_folder/m.llt" $tiny 2>&1)
  rc=$?
  set -e
  test $rc -eq 2 || fail "exit $rc: $out"
  printf '%s\n' "$out" | grep -q "m.llt: is a folder" || fail "no message naming the folder: $out"
  printf '%s\n' "$out" | grep -q "Encoding" && fail "refused only after the encoder passes: $out"
  test -z "$(ls "$work/out_is_folder" | grep -v '^m.llt$')" || fail "left: $(ls "$work/out_is_folder")"
  ;;
stale_temporaries)
  # A real kill during a write: under a 64-block file-size limit the kernel kills `train` with
  # SIGXFSZ while it writes its first checkpoint, leaving <out>.ckpt.tmp<pid>.
  # `setup` trained with the same settings, so the shader caches are warm and the first large write
  # is the checkpoint's; should a cache write be hit first, the next try finds that cache warmer.
  for try in 1 2 3; do
    rm -rf "$work/stale"
    mkdir -p "$work/stale"
    set +e
    # shellcheck disable=SC2086
    (ulimit -f 64 && exec "$cli" train --manifest "$work/scene/manifest.json" --out "$work/stale/m.llt" $tiny \
      >/dev/null 2>&1) 2>/dev/null
    rc=$?
    set -e
    test $rc -ne 0 || fail "train was not killed by the file-size limit"
    ls "$work/stale" | grep -q '^m.llt.ckpt.tmp[0-9]*$' && break
  done
  ls "$work/stale" | grep -q '^m.llt.ckpt.tmp[0-9]*$' || fail "the kill left no temporary: $(ls "$work/stale")"
  # What kills during the other writes leave (dead pids), and files that are not ours.
  for f in m.llt.tmp999999999 m.llt.log.json.tmp other.llt.tmp999999997 m.llt.tmpkeep; do
    echo partial >"$work/stale/$f"
  done
  # shellcheck disable=SC2086
  "$cli" train --manifest "$work/scene/manifest.json" --out "$work/stale/m.llt" $tiny >/dev/null 2>&1
  test -s "$work/stale/m.llt" || fail "no model"
  left=$(ls "$work/stale" | grep -E '^m\.llt(\.ckpt|\.log\.json)?\.tmp[0-9]*$' || true)
  test -z "$left" || fail "stale temporaries remain: $left"
  test -e "$work/stale/other.llt.tmp999999997" && test -e "$work/stale/m.llt.tmpkeep" || fail "removed a file not ours"
  ;;
*)
  fail "unknown case $case"
  ;;
esac
echo "ok: $case"
