#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Plot the thesis 3.3.5.2 validation manoeuvre simulated by the power-tiller model.

Reads the CSV written by `sim_validation_dump` (columns t,x,y,theta,v) and draws the path in the
world frame, the heading and the forward speed against time, with the three manoeuvre phases
(straight 20 s, right clutch out 5 s, straight 25 s) shaded.

    ./build-sim/bin/sim_validation_dump > /tmp/validation.csv
    python3 scripts/plot_validation_manoeuvre.py /tmp/validation.csv docs/img/validation_manoeuvre.png

With no CSV argument (or "-") the CSV is read from stdin.
"""
import argparse
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")  # headless: the plot goes to a file
import matplotlib.pyplot as plt  # noqa: E402

PHASES = [(0.0, 20.0, "straight, both clutches in"), (20.0, 25.0, "right clutch out"),
          (25.0, 50.0, "straight, right clutch in")]
COLOURS = ["#dbe9f6", "#fbe3d6", "#dbe9f6"]


def read_csv(stream):
    rows = list(csv.DictReader(stream))
    if not rows:
        sys.exit("plot_validation_manoeuvre: empty CSV")
    missing = {"t", "x", "y", "theta", "v"} - set(rows[0])
    if missing:
        sys.exit(f"plot_validation_manoeuvre: CSV lacks columns {sorted(missing)}")
    return {k: [float(r[k]) for r in rows] for k in ("t", "x", "y", "theta", "v")}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv", nargs="?", default="-", help="CSV from sim_validation_dump, - = stdin")
    ap.add_argument("png", nargs="?", default="docs/img/validation_manoeuvre.png")
    args = ap.parse_args()
    if args.csv == "-":
        d = read_csv(sys.stdin)
    else:
        with open(args.csv, newline="") as f:
            d = read_csv(f)

    t, x, y, v = d["t"], d["x"], d["y"], d["v"]
    heading_deg = [math.degrees(a) for a in d["theta"]]

    fig = plt.figure(figsize=(12, 6.5))
    grid = fig.add_gridspec(2, 2, width_ratios=[1.1, 1.0])
    ax_path = fig.add_subplot(grid[:, 0])
    ax_head = fig.add_subplot(grid[0, 1])
    ax_speed = fig.add_subplot(grid[1, 1], sharex=ax_head)

    for (t0, t1, label), colour in zip(PHASES, COLOURS):
        sel = [i for i, ti in enumerate(t) if t0 <= ti <= t1]
        ax_path.plot([x[i] for i in sel], [y[i] for i in sel], lw=2.2, label=f"{t0:g}-{t1:g} s: {label}")
        for ax in (ax_head, ax_speed):
            ax.axvspan(t0, t1, color=colour, lw=0)
    for ts in (0.0, 20.0, 25.0, 50.0):
        i = min(range(len(t)), key=lambda k: abs(t[k] - ts))
        ax_path.plot(x[i], y[i], "ko", ms=4)
        ax_path.annotate(f"{t[i]:g} s", (x[i], y[i]), textcoords="offset points", xytext=(6, 6))
    ax_path.set_aspect("equal", adjustable="datalim")
    ax_path.set_xlabel("world X [m]")
    ax_path.set_ylabel("world Y [m]")
    ax_path.set_title("Path of the centre of gravity (world frame)")
    ax_path.grid(True, alpha=0.4)
    ax_path.legend(loc="lower left", fontsize=8)

    ax_head.plot(t, heading_deg, "C3", lw=1.8)
    turn = heading_deg[min(range(len(t)), key=lambda k: abs(t[k] - 25.0))] - \
        heading_deg[min(range(len(t)), key=lambda k: abs(t[k] - 20.0))]
    ax_head.set_ylabel("heading theta [deg] (CCW +)")
    ax_head.set_title(f"Heading: {turn:.1f} deg during the 5 s turn, {heading_deg[-1]:.1f} deg final")
    ax_head.grid(True, alpha=0.4)

    ax_speed.plot(t, v, "C0", lw=1.8)
    ax_speed.set_xlabel("time [s]")
    ax_speed.set_ylabel("forward speed u [m/s]")
    ax_speed.set_ylim(bottom=0.0)
    ax_speed.grid(True, alpha=0.4)

    fig.suptitle("Power-tiller model, thesis 3.3.5.2 validation manoeuvre (3rd gear, throttle 0.8)")
    fig.tight_layout()
    fig.savefig(args.png, dpi=110)
    print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
