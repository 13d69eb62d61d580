# SPDX-License-Identifier: Apache-2.0
"""Furrow in Python (docs/python.md).

    import furrow
    g = furrow.Graph("graphs/vo_klt_icr.yaml", vars={"dataset": "data/d", "out": "out/x"},
                     set={"flow.max_features": 100})
    r = g.run(threads=2)              # replay; mode="live" paces the sources
    print(r.table)                    # the --stats table; r.stats has the numbers
    report = furrow.eval("out/x/trajectory.tum", "data/d/groundtruth.tum")  # = furrow eval --json
    ds = furrow.Dataset("data/d")
    for stamp, image in ds.frames("down", stop=10): ...
    gt = ds.groundtruth()             # arrays t (ns), t_s, x, y, theta

Nodes written in Python subclass furrow.Node (see furrow._nodes) and run in any graph as
`type: python.node` with `params: {module: my_vo.py, class: MyVo, ...}`.
"""
from ._furrow import (  # noqa: F401
    ABI_MAJOR, MESSAGE_TYPES, ActuatorCommand, Dataset, Diagnostics, EvalError, FlowField, Graph,
    GraphError, GroundDisplacement, GroundFlow, ImageFrame, ImagePair, MotionIncrement,
    NodeContext, OpaqueMessage, Pose2D, RangeBearing, RunError, RunResult, Scalar, ServoCommand,
    TagObservation, VehicleState, __version__, describe, eval, fusion, node_types, plugin_dirs,
    plugin_errors, stereo, vo)
from ._nodes import In, Node, Out, Param  # noqa: F401


def run(file, vars=None, set=None, **options):
    """Graph(file, vars, set).run(**options) in one call."""
    return Graph(file, vars=vars or {}, set=set).run(**options)


def read_tum(path):
    """A TUM trajectory file as arrays t (int64 ns), t_s, x, y, theta (yaw from the quaternion),
    for plots; the evaluation itself is furrow.eval."""
    import math

    import numpy as np
    t, x, y, th = [], [], [], []
    with open(path) as f:
        for line in f:
            s = line.split()
            if not s or s[0].startswith("#"):
                continue
            sec, frac = (s[0].split(".") + [""])[:2]
            ns = int(sec) * 1_000_000_000 + (int((frac + "000000000")[:9]) if frac else 0) * \
                (-1 if sec.startswith("-") else 1)
            qx, qy, qz, qw = map(float, s[4:8])
            t.append(ns)
            x.append(float(s[1]))
            y.append(float(s[2]))
            th.append(math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz)))
    t = np.array(t, dtype=np.int64)
    return {"t": t, "t_s": t * 1e-9, "x": np.array(x), "y": np.array(y), "theta": np.array(th)}
