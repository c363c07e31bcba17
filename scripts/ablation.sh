#!/usr/bin/env bash
# The paper's Table 4 ablation on the default simulated scene: training time and localization error
# with SCG and RSD, without RSD, without SCG, without both (demo-sized training, shipped encoder).
# Usage: scripts/ablation.sh [build-dir]   (after `make demo` has simulated out/demo/scene)
set -euo pipefail
build=${1:-build}
out=${LIGHTLOC_ABLATION_OUT:-out/ablation}
scene=${LIGHTLOC_DEMO_OUT:-out/demo}/scene/manifest.json
lightloc="$build/bin/lightloc"
[[ -f "$scene" ]] || "$lightloc" simulate --out "$(dirname "$scene")"
common=(--manifest "$scene" --random-encoder --widths 16,32,64,128,128,128,128,256,256 --classes 25 --passes 1 --scr-passes 1
        --scg-epochs 50 --scg-batch 64 --scr-epochs 12 --frames-per-step 4 --voxels-per-frame 64 --restart)
declare -A flags=([full]="" [no-rsd]="--no-rsd" [no-scg]="--no-scg" [no-scg-no-rsd]="--no-scg --no-rsd")

mkdir -p "$out"
printf '%-16s %12s %14s %14s\n' variant "train s" "mean pos m" "mean rot deg" > "$out/table.txt"
for v in full no-rsd no-scg no-scg-no-rsd; do
  t0=$(date +%s)
  # shellcheck disable=SC2086
  "$lightloc" train "${common[@]}" ${flags[$v]} --out "$out/$v.llt"
  t1=$(date +%s)
  "$lightloc" eval --model "$out/$v.llt" --manifest "$scene" --out "$out/$v-eval" > "$out/$v-eval.txt"
  python3 -c "import json,sys; m=json.load(open('$out/$v-eval/metrics.json'))['metrics']['overall']; print('%-16s %12d %14.2f %14.2f' % ('$v', $t1-$t0, m['position_m']['mean'], m['orientation_deg']['mean']))" >> "$out/table.txt"
done
cat "$out/table.txt"
