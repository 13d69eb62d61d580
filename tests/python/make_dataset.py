# SPDX-License-Identifier: Apache-2.0
"""Simulates scenarios/small_default.yaml (4 s, downward camera + stereo station + ground truth)
once into the build tree for the Python and view tests (a ctest fixture)."""
import os
import subprocess
import sys

data = os.environ["FURROW_TEST_DATASET"]
if os.path.exists(os.path.join(data, "dataset.yaml")):
    sys.exit(0)
os.makedirs(os.path.dirname(data), exist_ok=True)
scenario = os.path.join(os.environ["FURROW_SOURCE_DIR"], "scenarios", "small_default.yaml")
subprocess.run([os.environ["FURROW_BIN"], "sim", scenario, "--out", data], check=True)
