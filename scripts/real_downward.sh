#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The figures of docs/vo.md "Real recording", in one command: imports the real downward-camera
# recording ../shared/data/real/opticflow_direct_dev with `furrow import` and its spec
# experiments/real_opticflow_direct_dev/import.yaml, runs every downward VO graph and the plain
# OpenCV baseline on it, evaluates each against the motion capture with `furrow eval`, and prints
# one Markdown table row per graph: 1 s heading-increment RMS, whole-run heading RMS (unaligned:
# every graph starts at the true pose), and the frames without a motion estimate (the motion
# node's `furrow: degraded:` line).
#
#   scripts/real_downward.sh [OUT_DIR] [--set NODE.PARAM=VALUE ...]
#
# OUT_DIR defaults to out/real_downward. Extra arguments go to every `furrow run`; GRAPHS picks
# the graphs (default: all four), e.g.
#   GRAPHS="vo_klt_icr vo_klt_rigid" scripts/real_downward.sh out/real_nomask --set flow.edge_mask=false
# FURROW (default build/bin/furrow) and FURROW_SHARED_DATA (default ../shared/data) may be set. The recording has no licence: it is
# read where it lies and never copied into the repository.
set -euo pipefail
cd "$(dirname "$0")/.."
FURROW=${FURROW:-build/bin/furrow}
SHARED=${FURROW_SHARED_DATA:-../shared/data}
REC="$SHARED/real/opticflow_direct_dev"
OUT=out/real_downward
if [[ $# -gt 0 && $1 != --* ]]; then OUT=$1; shift; fi
if [[ ! -f $REC/mocap.csv ]]; then
  echo "real_downward.sh: $REC not found (set FURROW_SHARED_DATA to the folder holding data/README.md)" >&2
  exit 1
fi
mkdir -p "$OUT"
DATA="$OUT/dataset"
"$FURROW" import experiments/real_opticflow_direct_dev/import.yaml --images "$REC/images" \
  --gt "$REC/mocap.csv" --out "$DATA" --force --quiet | tee "$OUT/import.txt"
echo
echo "| graph | 1 s heading-increment RMS [deg] | heading RMS, whole run [deg] | frames without motion |"
echo "| --- | --- | --- | --- |"
for g in ${GRAPHS:-vo_klt_icr vo_klt_rigid vo_phase_correlation vo_opencv_baseline}; do
  run="$OUT/$g"
  mkdir -p "$run"
  if ! "$FURROW" run "graphs/$g.yaml" --var dataset="$DATA" --var out="$run" --threads 2 "$@" \
      > "$run/run.txt" 2>&1; then
    why=$(grep -m1 "run failed" "$run/run.txt" | sed 's/^furrow: run failed: //' | cut -c1-140)
    echo "| $g | - | - | does not run: $why |"
    continue
  fi
  "$FURROW" eval --est "$run/trajectory.tum" --gt "$DATA/groundtruth.tum" --json "$run/eval.json" \
    > "$run/eval.txt"
  degraded=$(grep "furrow: degraded: motion " "$run/run.txt" | sed 's/^furrow: degraded: motion ([^)]*): //' || true)
  python3 - "$run/eval.json" "$g" "${degraded:-0 frames}" <<'PY'
import json, math, sys
j = json.load(open(sys.argv[1]))
inc = next(h for h in j["heading_increments"] if h["interval_s"] == 1)
deg = 180 / math.pi
print(f"| {sys.argv[2]} | {inc['rms_rad'] * deg:.2f} | {j['unaligned']['heading_abs_rad']['rmse'] * deg:.2f} | {sys.argv[3]} |")
PY
done
