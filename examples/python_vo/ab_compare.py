#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""A/B from Python: the C++ graph (graphs/vo_klt_icr.yaml) against its Python-prototype twin
(vo_klt_python.yaml) on the same dataset, scored by furrow.eval (the numbers of `furrow eval`),
plotted with matplotlib.

    PYTHONPATH=build/python python3 examples/python_vo/ab_compare.py DATASET [--out DIR]

Writes DIR/<variant>/trajectory.tum, DIR/ab.png (trajectories and ATE) and DIR/ab.json, and
prints a table. DIR defaults to out/python_ab.
"""
import argparse
import json
import os
import sys

import furrow

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
VARIANTS = {
    "cpp_icr": os.path.join(ROOT, "graphs", "vo_klt_icr.yaml"),
    "python_rigid": os.path.join(HERE, "vo_klt_python.yaml"),
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--out", default="out/python_ab")
    ap.add_argument("--threads", type=int, default=0)
    ap.add_argument("--no-plot", action="store_true")
    a = ap.parse_args()
    gt = os.path.join(a.dataset, "groundtruth.tum")
    results = {}
    for name, graph in VARIANTS.items():
        out = os.path.join(a.out, name)
        run = furrow.run(graph, vars={"dataset": a.dataset, "out": out}, threads=a.threads)
        report = furrow.eval(os.path.join(out, "trajectory.tum"), gt)
        stats = {s["id"]: s for s in run.stats}
        results[name] = {"graph": graph, "wall_s": run.wall_s, "report": report,
                         "motion_p50_us": stats["motion"]["p50_us"]}
    print(f"{'variant':<14} {'ATE rmse m':>11} {'ATE max m':>10} {'final %':>8} {'motion p50 us':>14} {'wall s':>7}")
    for name, r in results.items():
        ate = r["report"]["aligned_se2"]["ate_m"]
        final = r["report"]["aligned_se2"]["final"]["percent_of_distance"]
        print(f"{name:<14} {ate['rmse']:>11.4f} {ate['max']:>10.4f} {final:>8.2f} "
              f"{r['motion_p50_us']:>14.1f} {r['wall_s']:>7.2f}")
    with open(os.path.join(a.out, "ab.json"), "w") as f:
        json.dump(results, f, indent=1)
    if a.no_plot:
        return 0
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    truth = furrow.Dataset(a.dataset).groundtruth()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.8))
    ax.plot(truth["x"], truth["y"], "k--", lw=1.5, label="ground truth")
    for name in results:
        est = furrow.read_tum(os.path.join(a.out, name, "trajectory.tum"))
        ax.plot(est["x"], est["y"], lw=1.5, label=name)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend()
    ax.set_title("trajectories (unaligned)")
    names = list(results)
    bx.bar(names, [results[n]["report"]["aligned_se2"]["ate_m"]["rmse"] for n in names], color=["C0", "C1"])
    bx.set_ylabel("ATE RMSE after SE(2) alignment (m)")
    bx.set_title(os.path.basename(os.path.normpath(a.dataset)))
    fig.tight_layout()
    png = os.path.join(a.out, "ab.png")
    fig.savefig(png, dpi=110)
    print("plot:", png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
