#!/bin/sh
# SPDX-License-Identifier: Apache-2.0
# How well does a chessboard calibration of two web cameras know the rig? Leave-one-out
# (jackknife) over the 13 real pairs of ../shared/data/calibration/chessboard_stereo with
# `furrow calibrate stereo`: the spread of the 13 estimates, times sqrt(n - 1), is the standard
# error of each parameter (Efron & Stein). These are the magnitudes of the simulator's
# `stereo_calibration` source (docs/simulator.md, "Error budget").
#
#   scripts/calibration_jackknife.sh [build/bin/furrow] [../shared/data/calibration/chessboard_stereo]
set -eu
FURROW=${1:-build/bin/furrow}
DATA=${2:-../shared/data/calibration/chessboard_stereo}
[ -d "$DATA" ] || { echo "no calibration images at $DATA" >&2; exit 1; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
"$FURROW" calibrate stereo --left "$DATA/left*.jpg" --right "$DATA/right*.jpg" --pattern 9x6 \
  --square 0.025 --out "$TMP/all.yaml" > "$TMP/all.log"
for L in "$DATA"/left*.jpg; do
  n=$(basename "$L" .jpg | sed 's/left//')
  d="$TMP/without_$n"
  mkdir -p "$d"
  for M in "$DATA"/left*.jpg; do
    m=$(basename "$M" .jpg | sed 's/left//')
    [ "$m" = "$n" ] && continue
    ln -s "$(cd "$(dirname "$M")" && pwd)/left$m.jpg" "$d/left$m.jpg"
    ln -s "$(cd "$(dirname "$M")" && pwd)/right$m.jpg" "$d/right$m.jpg"
  done
  "$FURROW" calibrate stereo --left "$d/left*.jpg" --right "$d/right*.jpg" --pattern 9x6 \
    --square 0.025 --out "$d.yaml" > "$d.log"
done
# numpy only (Debian python3-numpy): OpenCV's distortion model and rectification by hand.
/usr/bin/python3 - "$TMP" <<'EOF'
import glob, math, re, sys
import numpy as np
def matrix(text, key):
    m = re.search(key + r":\s*!!opencv-matrix\s*rows:\s*(\d+)\s*cols:\s*(\d+).*?data:\s*\[([^\]]*)\]", text, re.S)
    return np.array([float(v) for v in m.group(3).replace("\n", " ").split(",")]).reshape(int(m.group(1)), int(m.group(2)))
def load(path):
    t = open(path).read()
    c = {k: matrix(t, k) for k in ("camera_matrix_left", "distortion_coefficients_left",
         "camera_matrix_right", "distortion_coefficients_right", "R", "T", "R1", "R2", "P1", "P2")}
    c["baseline"] = float(re.search(r"^baseline:\s*([-0-9.eE+]+)", t, re.M).group(1))
    return c
def distort(xy, d):
    k1, k2, p1, p2, k3 = d.ravel()[:5]
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    rad = 1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 ** 3
    return np.stack([x * rad + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                     y * rad + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y], 1)
def project(X, K, d):
    xy = distort(X[:, :2] / X[:, 2:3], d)
    return xy @ K[:2, :2].T + K[:2, 2]
def undistort(uv, K, d):
    xd = (uv - K[:2, 2]) @ np.linalg.inv(K[:2, :2]).T
    x = xd.copy()
    for _ in range(50):
        x = x - (distort(x, d) - xd)
    return x
def rectify(uv, K, d, R, P):
    x = undistort(uv, K, d)
    ray = np.hstack([x, np.ones((len(x), 1))]) @ R.T
    p = ray @ P[:, :3].T
    return p[:, :2] / p[:, 2:3]
def errors(truth, est):
    # Points 2-12 m in front of the true left camera across the view, through the true cameras;
    # where each calibration puts them after rectification: row mismatch, and the disparity as
    # an angle (d / f) against the truth's own rectification.
    X = np.array([[x * z / 5, y * z / 5, z] for z in (2.0, 4.0, 8.0, 12.0)
                  for x in (-1.5, 0, 1.5) for y in (-1, 0, 1)])
    ul = project(X, truth["camera_matrix_left"], truth["distortion_coefficients_left"])
    Xr = X @ truth["R"].T + truth["T"].ravel()
    ur = project(Xr, truth["camera_matrix_right"], truth["distortion_coefficients_right"])
    def rect(c):
        a = rectify(ul, c["camera_matrix_left"], c["distortion_coefficients_left"], c["R1"], c["P1"])
        b = rectify(ur, c["camera_matrix_right"], c["distortion_coefficients_right"], c["R2"], c["P2"])
        return a, b, c["P1"][0, 0]
    ta, tb, tf = rect(truth)
    ea, eb, ef = rect(est)
    rows = ea[:, 1] - eb[:, 1]
    dang = (ea[:, 0] - eb[:, 0]) / ef - (ta[:, 0] - tb[:, 0]) / tf
    depth_true = tf * truth["baseline"] / (ta[:, 0] - tb[:, 0])
    depth_est = ef * est["baseline"] / (ea[:, 0] - eb[:, 0])
    return rows.mean() / ef, dang.mean(), np.median(depth_est / depth_true - 1), np.abs(rows).max()
full = load(sys.argv[1] + "/all.yaml")
loo = [load(p) for p in sorted(glob.glob(sys.argv[1] + "/without_*.yaml"))]
n = len(loo)
def jack(v):
    v = np.array(v)
    return math.sqrt((n - 1) / n * ((v - v.mean()) ** 2).sum())
print(f"{n} leave-one-out calibrations; jackknife standard errors against the full calibration")
for key, name in (("camera_matrix_left", "fx left"), ("camera_matrix_right", "fx right")):
    print(f"  {name:26s} {jack([c[key][0, 0] for c in loo]):.3f} px of {full[key][0, 0]:.1f}")
for key, name in (("camera_matrix_left", "cx left"), ("camera_matrix_right", "cx right")):
    print(f"  {name:26s} {jack([c[key][0, 2] for c in loo]):.3f} px")
print(f"  {'baseline':26s} {100 * jack([c['baseline'] for c in loo]) / full['baseline']:.3f} %")
e = [errors(full, c) for c in loo]
f = full["P1"][0, 0]
r = jack([x[0] for x in e]); a = jack([x[1] for x in e])
print(f"  {'rectified row offset':26s} {r * 1e3:.3f} mrad = {r * f:.3f} px at f {f:.0f} px (worst point of any: {max(x[3] for x in e):.2f} px)")
print(f"  {'disparity offset':26s} {a * 1e3:.3f} mrad = {a * f:.3f} px (at 700 px: {a * 700:.3f} px)")
print(f"  {'range scale':26s} {100 * jack([x[2] for x in e]):.3f} %")
EOF
