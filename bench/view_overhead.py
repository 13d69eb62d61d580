#!/usr/bin/env python3
"""The live view's cost on the field-test replay (docs/view.md), side by side in one run:

  none     furrow run graphs/field_test.yaml                       (no view)
  idle     ... --view 0                                            (view, no browser)
  browser  ... --view 0 --view-wait, headless chromium connected   (view, a browser watching)

Rounds interleave the three, so machine load hits them alike; the median of each and its ratio
to `none` are printed. Wall time of the whole command (load, run, write view.json).

    python3 bench/view_overhead.py DATASET [--rounds 5] [--furrow build/bin/furrow]

DATASET: e.g. `furrow sim scenarios/field_test.yaml --out out/datasets/field_test`.
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run(furrow, dataset, out, mode, chromium):
    cmd = [furrow, "run", os.path.join(ROOT, "graphs", "field_test.yaml"), "--var", "dataset=" + dataset,
           "--var", "out=" + out]
    if mode != "none":
        cmd += ["--view", "0"]
    if mode == "browser":
        cmd += ["--view-wait"]
    t0 = time.monotonic()
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    browser = None
    if mode == "browser":
        for line in p.stderr:
            if "view at http://" in line:
                url = line.split("view at ")[1].split()[0]
                profile = tempfile.mkdtemp(prefix="chromium_")
                browser = subprocess.Popen(
                    [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                     "--disable-background-networking", "--disable-component-update", "--disable-sync",
                     "--disable-dev-shm-usage", "--user-data-dir=" + profile, "--remote-debugging-port=0", url],
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            if "a browser is connected" in line:
                t0 = time.monotonic()  # timed from when the run starts, the browser watching
                break
        p.stderr.read()
    else:
        p.stderr.read()
    p.wait()
    wall = time.monotonic() - t0
    if browser:
        browser.terminate()
        browser.wait()
    if p.returncode != 0:
        sys.exit(f"{mode}: furrow run failed")
    return wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--furrow", default=os.path.join(ROOT, "build", "bin", "furrow"))
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="view_overhead_")
    times = {"none": [], "idle": [], "browser": []}
    for r in range(a.rounds):
        for mode in times:
            times[mode].append(run(a.furrow, a.dataset, os.path.join(out, mode), mode, a.chromium))
        print(f"round {r + 1}: " + ", ".join(f"{m} {t[-1]:.2f} s" for m, t in times.items()), flush=True)
    base = statistics.median(times["none"])
    print(f"\nmedian of {a.rounds} (field-test replay, wall s):")
    for mode, t in times.items():
        m = statistics.median(t)
        print(f"  {mode:<8} {m:7.3f} s   x{m / base:.3f}   ({100 * (m / base - 1):+.1f} %)")


if __name__ == "__main__":
    main()
