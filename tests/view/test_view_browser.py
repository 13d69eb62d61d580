# SPDX-License-Identifier: Apache-2.0
"""The live view in a real browser (Debian chromium, headless) against a replayed run.

1. `furrow run graphs/field_test.yaml --view 0` replays the small dataset (no browser connected)
   and writes OUT/view.json;
2. `furrow view OUT --port 0` serves it;
3. chromium loads the page: the DOM must show the pose and the station's fixes with the gate's
   decisions, the NIS summary and the node table; a screenshot is kept as an artefact.
No step waits for a time: the server prints its address when it listens, chromium's virtual time
budget lets the page's fetch finish before the DOM is dumped, and the page is loaded again (a
bounded number of times) while it does not yet say the run finished.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

FURROW = os.environ["FURROW_BIN"]
SOURCE = os.environ["FURROW_SOURCE_DIR"]
DATASET = os.environ["FURROW_TEST_DATASET"]
ARTEFACTS = os.environ["FURROW_VIEW_ARTEFACTS"]
CHROMIUM = os.environ.get("FURROW_CHROMIUM") or shutil.which("chromium") or ""


def fail(msg):
    print("FAIL:", msg)
    sys.exit(1)


def chromium(*args, profile):
    # The flags of docs/view.md: no sandbox (root in CI), no network but the page's own server.
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           "--disable-dev-shm-usage", "--user-data-dir=" + profile, "--virtual-time-budget=15000", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120)


def main():
    if not CHROMIUM or not os.path.exists(CHROMIUM):
        fail("chromium is not installed (apt-get install chromium; ./setup.sh installs it): "
             "the view's browser test cannot run")
    os.makedirs(ARTEFACTS, exist_ok=True)
    work = tempfile.mkdtemp(prefix="view_", dir=ARTEFACTS)
    out = os.path.join(work, "out")
    r = subprocess.run([FURROW, "run", os.path.join(SOURCE, "graphs", "field_test.yaml"), "--var",
                        "dataset=" + DATASET, "--var", "out=" + out, "--view", "0"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        fail("furrow run --view failed:\n" + r.stderr)
    if "view at http://127.0.0.1:" not in r.stderr:
        fail("furrow run --view did not say where it serves:\n" + r.stderr)
    for tap in ("pose <- ekf.pose", "truth <- data.groundtruth", "fix <- station.range_bearing.range",
                "image <- down.camera.undistort.out", "flow <- down.flow.flow"):
        if tap not in r.stderr:
            fail(f"the view did not tap '{tap}':\n" + r.stderr)
    if not os.path.exists(os.path.join(out, "view.json")):
        fail("no view.json in " + out)

    server = subprocess.Popen([FURROW, "view", out, "--port", "0"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        line = server.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:\d+/)", line)
        if not m:
            fail("furrow view printed no address: " + line + server.stderr.read())
        url = m.group(1)
        # The replay reaches the page over a WebSocket, which chromium's virtual time does not
        # wait for: on a loaded machine the DOM can be dumped before the stream has arrived. Load
        # again (a fresh profile each time) until the page says the run finished, at most 6 times;
        # the checks below then judge what it shows.
        for attempt in range(6):
            profile = tempfile.mkdtemp(prefix="chromium_", dir=work)
            d = chromium("--dump-dom", url, profile=profile)
            dom = d.stdout
            if 'class="finished"' in dom:
                break
            print(f"page not finished after load {attempt + 1}; loading again")
        with open(os.path.join(ARTEFACTS, "field_test_view.html"), "w") as f:
            f.write(dom)
        pose = re.search(r'id="pose">pose: x <b>(-?\d+\.\d+)</b> m, y <b>(-?\d+\.\d+)</b> m', dom)
        if not pose:
            fail("the page shows no pose:\n" + dom[:3000] + "\n" + d.stderr[-2000:])
        fixes = re.search(r'id="fixes">fixes: <b>(\d+)</b> \(accepted <b>(\d+)</b>, gated <b>(\d+)</b>', dom)
        if not fixes:
            fail("the page shows no fixes:\n" + dom[:3000])
        n, accepted, gated = map(int, fixes.groups())
        if n < 5 or accepted + gated == 0 or accepted + gated > n:
            fail(f"implausible fixes on the page: {n} fixes, {accepted} accepted, {gated} gated")
        if not re.search(r'id="error">error: <b>\d+\.\d+</b> m', dom):
            fail("the page shows no error against the ground truth (no true trail?)")
        if 'class="finished"' not in dom:
            fail("the page does not say the run finished")
        if "<td>ekf</td><td>fusion.ekf</td>" not in dom:
            fail("the node table lacks the EKF")
        # The pose on the page is the run's last EKF pose (trajectory.tum's last line).
        with open(os.path.join(out, "trajectory.tum")) as f:
            last = [l.split() for l in f if l.strip() and not l.startswith("#")][-1]
        x, y = float(pose.group(1)), float(pose.group(2))
        if abs(x - float(last[1])) > 2e-3 or abs(y - float(last[2])) > 2e-3:
            fail(f"page pose ({x}, {y}) is not the last estimate ({last[1]}, {last[2]})")
        shot = os.path.join(ARTEFACTS, "field_test_view.png")
        if os.path.exists(shot):
            os.remove(shot)
        s = chromium("--screenshot=" + shot, "--window-size=1400,1000", "--hide-scrollbars", url,
                     profile=tempfile.mkdtemp(prefix="chromium_", dir=work))
        if not os.path.exists(shot) or os.path.getsize(shot) < 10000:
            fail("no screenshot: " + s.stderr[-2000:])
        print(f"view ok: pose ({x}, {y}), {n} fixes ({accepted} accepted, {gated} gated); "
              f"screenshot {shot}")
    finally:
        server.terminate()
        server.wait(timeout=30)
    print("1 passed, 0 failed")


if __name__ == "__main__":
    main()
