#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# Simulates every scenario given (default: the clean reference scenarios scenarios/*.yaml) into
# OUTDIR and prints one sha256 per dataset file, so two builds can be compared byte for byte:
#   scripts/dataset_hashes.sh build/bin/furrow /tmp/h_new > new.txt
#   scripts/dataset_hashes.sh /path/to/other/furrow /tmp/h_old > old.txt && diff old.txt new.txt
set -eu
FURROW=$1
OUT=$2
shift 2
[ $# -gt 0 ] || set -- scenarios/*.yaml
mkdir -p "$OUT"
for S in "$@"; do
  n=$(basename "$S" .yaml)
  "$FURROW" sim "$S" --out "$OUT/$n" --force --quiet > /dev/null
  (cd "$OUT/$n" && find . -type f | LC_ALL=C sort | xargs sha256sum) | sed "s|  \./|  $n/|"
  rm -rf "$OUT/$n"
done
