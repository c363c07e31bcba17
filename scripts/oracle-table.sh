#!/usr/bin/env bash
# The degraded-oracle table of docs/solvers.md: how good must the scene coordinates be? Runs
# `lightloc eval --oracle` on a scene with a model (used only for its preprocessing settings) for
# both solvers at outlier shares 0, 50, 80, 90, 95 % and noise 0.5, 1, 3 m, and prints a Markdown
# table (mean / median position and orientation error, frames without a pose, of all frames).
# Usage: scripts/oracle-table.sh MODEL MANIFEST [FRAMES a:b] [BUILD_DIR]
set -euo pipefail
model=$1
manifest=$2
frames=${3:-0:}
build=${4:-build}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
echo "| solver | degradation | mean / median position error | mean / median orientation error | frames without a pose | within 2 m & 5 deg |"
echo "|---|---|---|---|---|---|"
for solver in sc2pcr ransac; do
  for setting in "outliers 0" "outliers 0.5" "outliers 0.8" "outliers 0.9" "outliers 0.95" \
                 "noise 0.5" "noise 1" "noise 3"; do
    set -- $setting
    "$build/bin/lightloc" eval --model "$model" --manifest "$manifest" --frames "$frames" --solver "$solver" \
      --oracle "--oracle-$1" "$2" --out "$out/run" > /dev/null 2> "$out/log" || { cat "$out/log"; exit 1; }
    /usr/bin/python3 - "$out/run/metrics.json" "$solver" "$1" "$2" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))["metrics"]["overall"]
solver, kind, value = sys.argv[2:5]
label = "%g %% outliers" % (100 * float(value)) if kind == "outliers" else "noise sigma %s m" % value
f = lambda x: "-" if x is None else "%.3f" % x
print("| %s | %s | %s / %s m | %s / %s deg | %d of %d | %.1f %% |" % (
    solver, label, f(m["position_m"]["mean"]), f(m["position_m"]["median"]),
    f(m["orientation_deg"]["mean"]), f(m["orientation_deg"]["median"]),
    m["failures"], m["frames"], 100 * (m["within_joint"]["fraction"] or 0)))
PY
  done
done
