#!/bin/bash
# SPDX-License-Identifier: Apache-2.0
# Field-test replay, two checkouts side by side (docs/performance.md "field-test graph replay"):
# runs `furrow run graphs/field_test.yaml` of checkout A and of checkout B on one dataset, N
# rounds, alternating which goes first, and prints per run the 1-minute load average before it,
# wall, user and system seconds, then the medians, the real-time factor and whether every output
# file of each run is byte-identical to A's first run.
#
#   bench/field_replay_ab.sh BASE_CHECKOUT NEW_CHECKOUT DATASET [N=5] [OUT=/tmp/field_replay_ab]
#   bench/field_replay_ab.sh /work/main . /tmp/ft 5
#
# Each checkout needs build/bin/furrow. The dataset: `furrow sim scenarios/field_test.yaml --out D`
# (61.2 s of data, seed 71).
set -eu
if [ $# -lt 3 ]; then
  sed -n '3,12p' "$0" >&2
  exit 2
fi
A=$(cd "$1" && pwd)
B=$(cd "$2" && pwd)
D=$(cd "$3" && pwd)
N=${4:-5}
OUT=${5:-/tmp/field_replay_ab}
DURATION=61.2
mkdir -p "$OUT"
for side in A B; do
  dir=${!side}
  [ -x "$dir/build/bin/furrow" ] || { echo "$dir/build/bin/furrow: not built" >&2; exit 2; }
done
for i in $(seq 1 "$N"); do
  if [ $((i % 2)) = 1 ]; then order="A B"; else order="B A"; fi
  for side in $order; do
    dir=${!side}
    load=$(cut -d' ' -f1 /proc/loadavg)
    rm -rf "$OUT/$side$i"
    (cd "$dir" && /usr/bin/time -f "%e %U %S" -o "$OUT/$side$i.time" build/bin/furrow run \
      graphs/field_test.yaml --var dataset="$D" --var out="$OUT/$side$i" > "$OUT/$side$i.log" 2>&1) ||
      { echo "run $side$i failed: $OUT/$side$i.log" >&2; exit 1; }
    same=identical
    for f in "$OUT/A1"/*; do
      [ -e "$OUT/A1" ] || break
      cmp -s "$f" "$OUT/$side$i/$(basename "$f")" || same=DIFFERENT
    done
    echo "round $i $side load $load wall/user/sys $(cat "$OUT/$side$i.time") outputs $same"
  done
done
python3 - "$OUT" "$N" "$DURATION" <<'PY'
import statistics, sys
out, n, duration = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
for side in "AB":
    runs = [list(map(float, open(f"{out}/{side}{i}.time").read().split()[-3:])) for i in range(1, n + 1)]
    wall = statistics.median(r[0] for r in runs)
    cpu = statistics.median(r[1] + r[2] for r in runs)
    print(f"{side}: median wall {wall:.2f} s ({min(r[0] for r in runs):.2f}-{max(r[0] for r in runs):.2f})"
          f" = {duration / wall:.1f}x real time, median CPU {cpu:.2f} s")
PY
