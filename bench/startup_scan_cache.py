#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Start-up time of `furrow` with and without the plugin scan cache (docs/plugin_abi.md, "Crashes").

Runs `furrow nodes` and `furrow check graphs/field_test.yaml` with FURROW_PLUGIN_CACHE=0 (every
start runs furrow-plugin-scanner, as before the cache) and with a warm cache in a temporary file,
taking turns so that the load of a shared machine hits both alike; prints medians and spread.

    python3 bench/startup_scan_cache.py [--furrow build/bin/furrow] [--rounds 5]
"""
import argparse
import os
import statistics
import subprocess
import tempfile
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--furrow", default="build/bin/furrow")
    ap.add_argument("--rounds", type=int, default=5)
    a = ap.parse_args()
    cache = os.path.join(tempfile.mkdtemp(prefix="furrow_scan_cache_"), "plugin-scan.cache")
    envs = [("no cache", dict(os.environ, FURROW_PLUGIN_CACHE="0")),
            ("cache", dict(os.environ, FURROW_PLUGIN_CACHE=cache))]
    cmds = [[a.furrow, "nodes"], [a.furrow, "check", "graphs/field_test.yaml"]]
    subprocess.run(cmds[0], env=envs[1][1], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   check=True)  # fills the cache
    times = {}
    for r in range(a.rounds):
        for c in cmds:
            for name, env in (envs if r % 2 == 0 else envs[::-1]):
                t0 = time.monotonic()
                subprocess.run(c, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               check=True)
                times.setdefault((" ".join(c[1:]), name), []).append(time.monotonic() - t0)
    for (cmd, name), v in times.items():
        print(f"{cmd:34s} {name:9s} median {statistics.median(v):.3f} s  [{min(v):.3f} - {max(v):.3f}]")
    os.remove(cache)


if __name__ == "__main__":
    main()
