# SPDX-License-Identifier: Apache-2.0
"""A visual-odometry prototype in Python: the vehicle's motion from the ground flow field by a
trimmed least-squares rigid fit, in place of vo.icr's ICR bisectors (thesis 4.2.2).

Swapped into graphs/vo_klt_icr.yaml by editing the graph only (vo_klt_python.yaml here): same
input (vo.ground_projection's GroundFlow, metres, body frame), same output (GroundDisplacement:
body(k) in body(k-1)), so vo.odometry and everything after it are unchanged.
"""
import numpy as np

import furrow


def rigid_fit(src, dst):
    """R, t minimising sum |dst - (R src + t)|^2 (2-D Kabsch: closed form, no reflection)."""
    ms, md = src.mean(axis=0), dst.mean(axis=0)
    a, b = src - ms, dst - md
    sxx = np.sum(a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1])
    sxy = np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    theta = np.arctan2(sxy, sxx)
    c, s = np.cos(theta), np.sin(theta)
    R = np.array([[c, -s], [s, c]])
    return theta, R, md - R @ ms


class RigidVo(furrow.Node):
    """Vehicle motion from the ground flow by a trimmed rigid least-squares fit (Python prototype)

    prev = R(dtheta) cur + t over every track, then again over the (1 - trim) best-fitting ones,
    `iterations` times. Variances from the residuals of the tracks kept."""

    inputs = {"flow": furrow.In("GroundFlow", "ground flow (m, body frame) from vo.ground_projection")}
    outputs = {"displacement": furrow.Out("GroundDisplacement",
                                          "body(k) in body(k-1): dx, dy (m), dtheta (rad) with variances")}
    params = {
        "min_tracks": furrow.Param(6, "fewer tracks give zero motion with confidence 0", min=3),
        "trim": furrow.Param(0.25, "fraction of the worst residuals dropped before each refit",
                             min=0.0, max=0.8),
        "iterations": furrow.Param(2, "refits after the first fit", min=0, max=10),
        "min_variance": furrow.Param(1e-10, "floor of each variance", unit="m^2", min=0.0),
    }
    thesis = "4.2.2 (the same output as vo.icr, another estimator)"

    def process(self, stamp, inputs):
        f = inputs["flow"]
        prev, cur = f.prev.astype(np.float64), f.cur.astype(np.float64)
        p = self.params
        if len(prev) < p.min_tracks or not f.confidence > 0:
            self.context.count("too_few_tracks")
            return {"displacement": furrow.GroundDisplacement(camera=f.camera, confidence=0.0,
                                                              var_dx=1e-12, var_dy=1e-12,
                                                              var_dtheta=1e-12)}
        keep = np.ones(len(prev), dtype=bool)
        for it in range(p.iterations + 1):
            theta, R, t = rigid_fit(cur[keep], prev[keep])
            residual = np.linalg.norm(prev - (cur @ R.T + t), axis=1)
            if it < p.iterations:
                n_keep = max(p.min_tracks, int(round(len(prev) * (1.0 - p.trim))))
                keep = np.zeros(len(prev), dtype=bool)
                keep[np.argsort(residual)[:n_keep]] = True
        n = int(keep.sum())
        var_point = max(float(np.mean(residual[keep] ** 2)) / 2.0, p.min_variance)
        spread = float(np.mean(np.sum((cur[keep] - cur[keep].mean(axis=0)) ** 2, axis=1)))
        return {"displacement": furrow.GroundDisplacement(
            dx=float(t[0]), dy=float(t[1]), dtheta=float(theta),
            var_dx=var_point / n, var_dy=var_point / n,
            var_dtheta=max(var_point / (n * max(spread, 1e-12)), p.min_variance),
            confidence=float(np.clip(f.confidence, 0.0, 1.0)), camera=f.camera)}
