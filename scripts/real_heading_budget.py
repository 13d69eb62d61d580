#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Where a downward VO graph's heading error on the real recording comes from (issue 15).

  scripts/real_heading_budget.py DATASET RUN [RUN ...] [--mocap FILE] [--window S]

DATASET is the imported recording (scripts/real_downward.sh OUT makes OUT/dataset), each RUN a
folder with the graph's trajectory.tum (OUT/vo_klt_icr, ...). For each run it prints the 1 s
heading-increment RMS error (as `furrow eval`), then splits it into terms that have causes:

  shift    the error with the ground truth shifted in time by the best constant (searched over
           -60..+100 ms): a wrong exposure lag in the import, or an estimator that lags
  scale    the error left after fitting estimate = k * truth over the windows: a turn read short
  tilt     the windows' true rotation about the camera's own axis minus the true heading change
           (from the motion capture's full attitude, --mocap): what a method that measures image
           rotation cannot see; removed from the error, what is left is the method's own
  takeoff  the error from 4 s on (the first seconds are the take-off, frames out of focus)
  jitter   the frame clock: a line fitted to the frames' first logged times (the camera runs at a
           steady rate; the logging jitters), the residuals' range, and the error with the frames
           re-stamped on that line

No numpy: plain Python, so it runs wherever `furrow` does.
"""
import argparse
import bisect
import csv
import math
import os
import sys

DEG = 180.0 / math.pi


def read_tum(path):
    rows = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            v = [float(x) for x in line.split()]
            rows.append((v[0], 2.0 * math.atan2(v[6], v[7])))  # planar: yaw from qz, qw
    rows.sort()
    return [r[0] for r in rows], unwrap([r[1] for r in rows])


def unwrap(angles):
    out = [angles[0]]
    for a in angles[1:]:
        out.append(out[-1] + (a - out[-1] + math.pi) % (2 * math.pi) - math.pi)
    return out


class Series:
    """Linear interpolation of a time series (held at the ends)."""

    def __init__(self, t, v):
        self.t, self.v = t, v

    def __call__(self, t):
        i = bisect.bisect_left(self.t, t)
        if i <= 0:
            return self.v[0]
        if i >= len(self.t):
            return self.v[-1]
        t0, t1 = self.t[i - 1], self.t[i]
        a = (t - t0) / (t1 - t0) if t1 > t0 else 0.0
        return self.v[i - 1] + a * (self.v[i] - self.v[i - 1])


def windows(stamps, window):
    """(i, j) index pairs: j is the first stamp at least `window` after stamps[i]."""
    j = 0
    for i in range(len(stamps)):
        while j < len(stamps) and stamps[j] < stamps[i] + window:
            j += 1
        if j >= len(stamps):
            return
        yield i, j


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v)) * DEG if v else float("nan")


def quat_matrix(qx, qy, qz):
    qw = math.sqrt(max(0.0, 1.0 - qx * qx - qy * qy - qz * qz))
    x, y, z, w = qx, qy, qz, qw
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def read_mocap(path):
    """Sample times, camera-to-world attitudes, and the first logged time of every frame index."""
    times, mats, first = [], [], {}
    with open(path) as f:
        for r in csv.DictReader(f):
            t = float(r["time_s"])
            times.append(t)
            # the recording's quaternion turns world into camera coordinates (import.yaml:
            # gt-orientation world-in-tracked): the camera's attitude is its transpose
            m = quat_matrix(float(r["qx"]), float(r["qy"]), float(r["qz"]))
            mats.append([list(c) for c in zip(*m)])
            first.setdefault(int(r["frame"]), t)
    return times, mats, first


def frame_clock(first):
    """Least-squares line t = t0 + period * (index - mean index) through the first logged times."""
    idx = sorted(first)
    n = len(idx)
    mx = sum(idx) / n
    my = sum(first[f] for f in idx) / n
    period = sum((f - mx) * (first[f] - my) for f in idx) / sum((f - mx) ** 2 for f in idx)
    return idx, lambda f: my + period * (f - mx), period


def about_camera_axis(m0, m1):
    """Rotation angle about the camera's z axis between two attitudes (same convention both)."""
    # relative rotation m0^T m1; its in-plane part in the camera's x-y plane
    r10 = sum(m0[k][1] * m1[k][0] for k in range(3))
    r00 = sum(m0[k][0] * m1[k][0] for k in range(3))
    return math.atan2(r10, r00)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dataset")
    ap.add_argument("runs", nargs="+")
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--mocap", default=os.path.join(
        here, "..", "..", "shared", "data", "real", "opticflow_direct_dev", "mocap.csv"))
    ap.add_argument("--window", type=float, default=1.0)
    ap.add_argument("--takeoff", type=float, default=4.0)
    a = ap.parse_args(argv)

    for f in [os.path.join(a.dataset, "groundtruth.tum")] + [os.path.join(r, "trajectory.tum")
                                                            for r in a.runs]:
        if not os.path.isfile(f):
            print(f"real_heading_budget.py: {f} not found (scripts/real_downward.sh OUT writes "
                  f"OUT/dataset and OUT/GRAPH/trajectory.tum)", file=sys.stderr)
            return 2
    gt_t, gt_h = read_tum(os.path.join(a.dataset, "groundtruth.tum"))
    gt = Series(gt_t, gt_h)
    mocap = read_mocap(a.mocap) if os.path.exists(a.mocap) else None
    if mocap is None:
        print(f"note: {a.mocap} not found: no tilt or jitter terms", file=sys.stderr)

    print("| run | 1 s RMS | best shift | at best shift | scale k | after scale | tilt term | "
          "without tilt | from take-off end | re-stamped |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for run in a.runs:
        et, eh = read_tum(os.path.join(run, "trajectory.tum"))
        pairs = list(windows(et, a.window))

        def errors(shift=0.0, stamps=et, start=-1e9):
            return [(eh[j] - eh[i]) - (gt(stamps[j] + shift) - gt(stamps[i] + shift))
                    for i, j in pairs if stamps[i] >= start]

        base = rms(errors())
        shifts = [s / 1000.0 for s in range(-60, 101, 5)]
        best = min(shifts, key=lambda s: rms(errors(s)))
        est_inc = [eh[j] - eh[i] for i, j in pairs]
        gt_inc = [gt(et[j]) - gt(et[i]) for i, j in pairs]
        k = sum(e * g for e, g in zip(est_inc, gt_inc)) / sum(g * g for g in gt_inc)
        after_scale = rms([e - k * g for e, g in zip(est_inc, gt_inc)])
        takeoff = rms(errors(start=et[0] + a.takeoff))
        tilt = without_tilt = restamped = float("nan")
        if mocap is not None:
            mt, mm, first = mocap

            def attitude(t):
                i = min(max(bisect.bisect_left(mt, t), 0), len(mt) - 1)
                return mm[i]

            coupling = [about_camera_axis(attitude(et[i]), attitude(et[j])) - g
                        for (i, j), g in zip(pairs, gt_inc)]
            # the sign convention of the recording's quaternion decides whether the camera-axis
            # rotation is + or - the heading; take the one that agrees with the truth
            signs = [1, -1]
            err = errors()
            tilt = rms(coupling)
            without_tilt = min(rms([e - s * c for e, c in zip(err, coupling)]) for s in signs)
            # row k of the trajectory is frame idx[0] + k (every image is a row, in order)
            idx, clock, _ = frame_clock(first)
            line = [clock(idx[0] + kk) for kk in range(len(et))]
            off = sum(o - l for o, l in zip(et, line)) / len(et)
            restamped = rms(errors(stamps=[l + off for l in line]))
        print(f"| {os.path.basename(os.path.normpath(run))} | {base:.2f}° | {best * 1000:+.0f} ms | "
              f"{rms(errors(best)):.2f}° | {k:.3f} | {after_scale:.2f}° | {tilt:.2f}° | "
              f"{without_tilt:.2f}° | {takeoff:.2f}° | {restamped:.2f}° |")
    if mocap is not None:
        first = mocap[2]
        idx, clock, b = frame_clock(first)
        res = [first[f] - clock(f) for f in idx]
        print(f"\nframe clock: {b * 1000:.3f} ms per frame ({1 / b:.2f} fps) over {len(idx)} logged "
              f"indices; logged times {min(res) * 1000:+.1f} .. {max(res) * 1000:+.1f} ms "
              f"around that line")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
