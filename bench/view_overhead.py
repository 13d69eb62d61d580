#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The live view's cost on the field-test replay (docs/view.md), side by side in one run:

  none     furrow run graphs/field_test.yaml                       (no view)
  idle     ... --view 0                                            (view, no browser)
  socket   ... --view 0 --view-wait, a plain WebSocket client draining the stream (the server's
           whole cost, without a browser's drawing on the same cores)
  browser  ... --view 0 --view-wait, headless chromium connected   (view, a browser watching)

Rounds interleave the three, so machine load hits them alike; the median of each and its ratio
to `none` are printed. Wall time of the whole command (load, run, write view.json).

    python3 bench/view_overhead.py DATASET [--rounds 5] [--furrow build/bin/furrow]

DATASET: e.g. `furrow sim scenarios/field_test.yaml --out out/datasets/field_test`.
"""
import argparse
import base64
import os
import resource
import socket
import threading
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def drain_websocket(url, stop):
    """A minimal WebSocket client (RFC 6455 handshake, frames read and discarded): the page's
    traffic without the page. Runs until `stop` is set or the server closes."""
    host, port = url.split("//")[1].strip("/").split(":")
    s = socket.create_connection((host, int(port)))
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall((f"GET /ws HTTP/1.1\r\nHost: {host}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n").encode())
    s.settimeout(0.5)
    while not stop.is_set():
        try:
            if not s.recv(65536):
                break
        except socket.timeout:
            continue
        except OSError:
            break
    s.close()


def run(furrow, dataset, out, mode, chromium):
    cmd = [furrow, "run", os.path.join(ROOT, "graphs", "field_test.yaml"), "--var", "dataset=" + dataset,
           "--var", "out=" + out]
    if mode != "none":
        cmd += ["--view", "0"]
    if mode in ("browser", "socket"):
        cmd += ["--view-wait"]
    t0 = time.monotonic()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    p = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    browser = None
    stop = threading.Event()
    client = None
    if mode in ("browser", "socket"):
        for line in p.stderr:
            if "view at http://" in line and mode == "socket":
                url = line.split("view at ")[1].split()[0]
                client = threading.Thread(target=drain_websocket, args=(url, stop))
                client.start()
            elif "view at http://" in line:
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
    if client:
        stop.set()
        client.join()
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)  # furrow's alone: chromium is waited for later
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    if browser:
        browser.terminate()
        browser.wait()
        r2 = resource.getrusage(resource.RUSAGE_CHILDREN)
        print(f"  (chromium: {(r2.ru_utime - r1.ru_utime) + (r2.ru_stime - r1.ru_stime):.2f} s CPU from its start)",
              flush=True)
    if p.returncode != 0:
        sys.exit(f"{mode}: furrow run failed")
    return wall, cpu


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--furrow", default=os.path.join(ROOT, "build", "bin", "furrow"))
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    a = ap.parse_args()
    out = tempfile.mkdtemp(prefix="view_overhead_")
    times = {"none": [], "idle": [], "socket": [], "browser": []}
    cpus = {m: [] for m in times}
    for r in range(a.rounds):
        for mode in times:
            wall, cpu = run(a.furrow, a.dataset, os.path.join(out, mode), mode, a.chromium)
            times[mode].append(wall)
            cpus[mode].append(cpu)
        print(f"round {r + 1}: " + ", ".join(f"{m} {t[-1]:.2f} s ({cpus[m][-1]:.2f} s CPU)"
                                             for m, t in times.items()), flush=True)
    base = statistics.median(times["none"])
    cbase = statistics.median(cpus["none"])
    print(f"\nmedian of {a.rounds} (graphs/field_test.yaml replay; wall s, and furrow's own CPU s):")
    for mode, t in times.items():
        m, c = statistics.median(t), statistics.median(cpus[mode])
        print(f"  {mode:<8} wall {m:7.3f} s  x{m / base:.3f} ({100 * (m / base - 1):+.1f} %)   "
              f"CPU {c:7.3f} s  x{c / cbase:.3f} ({100 * (c / cbase - 1):+.1f} %)")


if __name__ == "__main__":
    main()
