#!/usr/bin/env bash
# The paper's Table 4 ablation on the default simulated scene: training time and localization error
# with and without SCG (and RSD, which only the MLP regressor has).
# Usage: scripts/ablation.sh [build-dir] [memory|mlp]   (memory: the demo's configuration, the default;
#        mlp: the released regressor at the earlier 12-epoch demo budget, with and without RSD)
set -euo pipefail
build=${1:-build}
regressor=${2:-memory}
out=${LIGHTLOC_ABLATION_OUT:-out/ablation}/$regressor
scene=${LIGHTLOC_DEMO_OUT:-out/demo}/scene/manifest.json
lightloc="$build/bin/lightloc"
[[ -f "$scene" ]] || "$lightloc" simulate --out "$(dirname "$scene")"
common=(--manifest "$scene" --random-encoder --widths 16,32,64,128,128,128,128,256,256 --classes 25 --passes 1 --scr-passes 1
        --scg-epochs 50 --scg-batch 64 --restart)
if [[ $regressor == memory ]]; then
  common+=(--encoder-init he --calibration-frames 16 --regressor memory --memory-dims 64 --cache-voxels 256)
  variants=(full no-scg)
else
  common+=(--scr-epochs 12 --frames-per-step 4 --voxels-per-frame 64)
  variants=(full no-rsd no-scg no-scg-no-rsd)
fi
declare -A flags=([full]="" [no-rsd]="--no-rsd" [no-scg]="--no-scg" [no-scg-no-rsd]="--no-scg --no-rsd")

mkdir -p "$out"
printf '%-16s %10s %12s %12s %12s %10s %8s\n' variant "train s" "mean pos m" "median m" "mean deg" "2m&5deg" "no pose" > "$out/table.txt"
for v in "${variants[@]}"; do
  t0=$(date +%s)
  # shellcheck disable=SC2086
  "$lightloc" train "${common[@]}" ${flags[$v]} --out "$out/$v.llt"
  t1=$(date +%s)
  "$lightloc" eval --model "$out/$v.llt" --manifest "$scene" --out "$out/$v-eval" > "$out/$v-eval.txt"
  python3 - "$out/$v-eval/metrics.json" "$v" $((t1 - t0)) >> "$out/table.txt" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["metrics"]["overall"]
print("%-16s %10s %12.2f %12.2f %12.2f %9.1f%% %8d" % (sys.argv[2], sys.argv[3], m["position_m"]["mean"],
      m["position_m"]["median"], m["orientation_deg"]["mean"], 100 * m["within_joint"]["fraction"], m["failures"]))
PY
done
cat "$out/table.txt"
