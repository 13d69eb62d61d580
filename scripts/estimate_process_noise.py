#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Kss, Kstheta, Kthetatheta of the EKF's process noise (thesis eq. 6.8, "experimentally
estimated") from one visual-odometry run against its ground truth (TUM files).

Chenavier-Crowley: over a stretch driven D metres while turning A radians, the odometry adds a
position variance Kss D (per axis) and a heading variance Kstheta D + Kthetatheta A. The run is cut
into consecutive stretches of `--stretch` metres; on each, the heading error of the odometry's own
increment and its position error in the stretch's start frame are taken; Kstheta and
Kthetatheta are the non-negative least-squares fit of the squared heading errors on (D, A), Kss the
mean squared position error per axis and metre (short stretches keep the heading's share small).

  furrow sim scenarios/thesis_noise_calibration.yaml --out /tmp/cal
  furrow run graphs/vo_klt_icr.yaml --var dataset=/tmp/cal --var out=/tmp/calvo $(thesis --set ...)
  scripts/estimate_process_noise.py /tmp/calvo/trajectory.tum /tmp/cal/groundtruth.tum
(docs/simulator.md, "Error budget" gives the exact command.)
"""
import argparse
import math

import numpy as np


def load(path):
    rows = []
    for line in open(path):
        if line.strip() and not line.startswith("#"):
            t, x, y, _, _, _, qz, qw = map(float, line.split()[:8])
            rows.append((t, x, y, 2 * math.atan2(qz, qw)))
    return np.array(rows)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("estimate")
    ap.add_argument("groundtruth")
    ap.add_argument("--stretch", type=float, default=1.0, help="metres per stretch")
    a = ap.parse_args()
    est, gt = load(a.estimate), load(a.groundtruth)
    # Ground truth at the estimate's stamps (linear; heading unwrapped first).
    th = np.unwrap(gt[:, 3])
    g = np.stack([np.interp(est[:, 0], gt[:, 0], gt[:, k]) for k in (1, 2)] +
                 [np.interp(est[:, 0], gt[:, 0], th)], 1)
    e = est[:, 1:4].copy()
    e[:, 2] = np.unwrap(e[:, 2])
    step = np.hypot(np.diff(g[:, 0]), np.diff(g[:, 1]))
    dist = np.concatenate([[0], np.cumsum(step)])
    turn = np.concatenate([[0], np.cumsum(np.abs(np.diff(g[:, 2])))])
    rows_h, rows_p = [], []
    i = 0
    while True:
        j = np.searchsorted(dist, dist[i] + a.stretch)
        if j >= len(dist):
            break
        D, A = dist[j] - dist[i], turn[j] - turn[i]
        eh = wrap((e[j, 2] - e[i, 2]) - (g[j, 2] - g[i, 2]))
        # Position increments in the stretch's start frame (each trajectory its own frame).
        def rel(p):
            c, s = math.cos(p[i, 2]), math.sin(p[i, 2])
            d = p[j, :2] - p[i, :2]
            return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
        ep = rel(e) - rel(g)
        rows_h.append((D, A, eh * eh))
        rows_p.append((D, ep @ ep / 2))
        i = j
    h = np.array(rows_h)
    p = np.array(rows_p)
    # Non-negative least squares for two coefficients: try both, then each alone.
    best = None
    for cols in ((0, 1), (0,), (1,)):
        X = h[:, cols]
        c, *_ = np.linalg.lstsq(X, h[:, 2], rcond=None)
        if np.all(c >= 0):
            r = ((X @ c - h[:, 2]) ** 2).sum()
            if best is None or r < best[0]:
                k = [0.0, 0.0]
                for n, col in enumerate(cols):
                    k[col] = c[n]
                best = (r, k)
    kst, ktt = best[1]
    kss = (p[:, 1] / p[:, 0]).mean()
    print(f"{len(h)} stretches of {a.stretch} m ({dist[-1]:.1f} m, {turn[-1]:.2f} rad turned)")
    print(f"k_ss: {kss:.4g}  # m^2 / m")
    print(f"k_stheta: {kst:.4g}  # rad^2 / m")
    print(f"k_thetatheta: {ktt:.4g}  # rad^2 / rad")


if __name__ == "__main__":
    main()
