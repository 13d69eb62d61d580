#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Plots for `furrow eval` (thesis Fig. 7.3-7.8 style), from the associated.csv it writes.

usage: plot_eval.py --csv associated.csv --out DIR [--align se2|none]
                    [--est-name NAME] [--gt-name NAME]

Writes DIR/trajectory.png, error_vs_distance.png, error_cdf.png and error_path.png.
Needs numpy and matplotlib (Debian: python3-matplotlib). Exit status 0 on success.
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402

DPI = 120
GT_COLOUR = "black"
EST_COLOUR = "tab:blue"
RAW_COLOUR = "tab:orange"


def load(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    data = np.atleast_1d(data)
    if data.size == 0:
        raise SystemExit(f"{path}: no rows")
    return data


def variant_columns(d, align):
    """(primary error, primary x, primary y, label), (other error, label)."""
    if align == "se2":
        return ((d["error_aligned_m"], d["est_aligned_x"], d["est_aligned_y"], "SE(2)-aligned"),
                (d["error_unaligned_m"], "unaligned"))
    return ((d["error_unaligned_m"], d["est_x"], d["est_y"], "unaligned"),
            (d["error_aligned_m"], "SE(2)-aligned"))


def legend_below(ax):
    """Legend under the axes: on a map any place inside may hide part of the path."""
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=8,
              frameon=False)


def finish(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_trajectory(d, align, names, out):
    (err, ex, ey, label), _ = variant_columns(d, align)
    fig, ax = plt.subplots(figsize=(7, 7.2))
    ax.plot(d["gt_x"], d["gt_y"], color=GT_COLOUR, lw=2.0, label=f"ground truth ({names[1]})")
    ax.plot(ex, ey, color=EST_COLOUR, lw=1.6, label=f"estimate, {label} ({names[0]})")
    if align == "se2":
        ax.plot(d["est_x"], d["est_y"], color=RAW_COLOUR, lw=1.0, ls="--", alpha=0.8,
                label="estimate as written (unaligned)")
    ax.plot(d["gt_x"][0], d["gt_y"][0], "o", color="tab:green", ms=8, label="start")
    ax.plot(d["gt_x"][-1], d["gt_y"][-1], "s", color=GT_COLOUR, ms=7, label="end (ground truth)")
    ax.plot(ex[-1], ey[-1], "s", color=EST_COLOUR, ms=7, label="end (estimate)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    rmse = float(np.sqrt(np.mean(err ** 2)))
    ax.set_title(f"Trajectory: estimate vs ground truth\nATE RMSE {rmse:.3f} m ({label})")
    ax.grid(True, alpha=0.3)
    legend_below(ax)
    finish(fig, os.path.join(out, "trajectory.png"))


def plot_error_vs_distance(d, align, out):
    (err, _, _, label), (other, other_label) = variant_columns(d, align)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(d["distance_m"], err, color=EST_COLOUR, lw=1.5, label=f"position error, {label}")
    ax.plot(d["distance_m"], other, color=RAW_COLOUR, lw=1.0, ls="--",
            label=f"position error, {other_label}")
    ax.axhline(float(np.mean(err)), color=EST_COLOUR, lw=0.8, ls=":",
               label=f"mean {np.mean(err):.3f} m ({label})")
    ax.set_xlabel("distance travelled along the ground truth [m]")
    ax.set_ylabel("position error [m]")
    ax.set_title("Position error vs distance travelled")
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    finish(fig, os.path.join(out, "error_vs_distance.png"))


def plot_cdf(d, align, out):
    (err, _, _, label), (other, other_label) = variant_columns(d, align)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for values, lab, colour, style in ((err, label, EST_COLOUR, "-"),
                                       (other, other_label, RAW_COLOUR, "--")):
        s = np.sort(values)
        frac = np.arange(1, s.size + 1) / s.size
        ax.step(s, frac, where="post", color=colour, ls=style, lw=1.5, label=lab)
    s = np.sort(err)
    for p in (0.7, 0.95):
        q = float(s[min(s.size - 1, int(np.ceil(p * s.size - 1e-9)) - 1)])
        ax.axhline(p, color="grey", lw=0.7, ls=":")
        ax.axvline(q, color="grey", lw=0.7, ls=":")
        ax.annotate(f"{p:.0%} below {q:.3f} m", (q, p), textcoords="offset points",
                    xytext=(6, -12), fontsize=8)
    ax.set_xlabel("position error [m]")
    ax.set_ylabel("fraction of poses with error <= x")
    ax.set_title("Cumulative distribution of the position error")
    ax.set_xlim(left=0)
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    finish(fig, os.path.join(out, "error_cdf.png"))


def plot_error_path(d, align, out):
    (err, ex, ey, label), _ = variant_columns(d, align)
    fig, ax = plt.subplots(figsize=(7.5, 7))
    x, y = d["gt_x"], d["gt_y"]
    ax.plot(ex, ey, color="grey", lw=0.8, ls="--", alpha=0.7, label=f"estimate ({label})")
    if x.size >= 2:
        points = np.column_stack([x, y]).reshape(-1, 1, 2)
        segments = np.concatenate([points[:-1], points[1:]], axis=1)
        seg_err = 0.5 * (err[:-1] + err[1:])
        lc = LineCollection(segments, cmap="viridis", linewidths=4)
        lc.set_array(seg_err)
        lc.set_clim(0, max(float(np.max(err)), 1e-9))
        ax.add_collection(lc)
        bar = fig.colorbar(lc, ax=ax)
    else:
        sc = ax.scatter(x, y, c=err, cmap="viridis", s=40)
        bar = fig.colorbar(sc, ax=ax)
    bar.set_label(f"position error [m] ({label})")
    ax.plot(x[0], y[0], "o", color="tab:green", ms=8, label="start")
    ax.autoscale()
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Error distribution along the path (ground truth coloured by error)")
    ax.grid(True, alpha=0.3)
    legend_below(ax)
    finish(fig, os.path.join(out, "error_path.png"))


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--csv", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--align", choices=("se2", "none"), default="se2")
    ap.add_argument("--est-name", default="estimate")
    ap.add_argument("--gt-name", default="ground truth")
    args = ap.parse_args(argv)
    d = load(args.csv)
    os.makedirs(args.out, exist_ok=True)
    names = (args.est_name, args.gt_name)
    plot_trajectory(d, args.align, names, args.out)
    plot_error_vs_distance(d, args.align, args.out)
    plot_cdf(d, args.align, args.out)
    plot_error_path(d, args.align, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
