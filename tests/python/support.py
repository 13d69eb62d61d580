# SPDX-License-Identifier: Apache-2.0
"""Paths and helpers shared by the Python tests (set by tests/python/CMakeLists.txt)."""
import os
import subprocess
import tempfile

FURROW = os.environ["FURROW_BIN"]
SOURCE = os.environ["FURROW_SOURCE_DIR"]
DATASET = os.environ["FURROW_TEST_DATASET"]
OUT = os.environ["FURROW_TEST_OUT"]
os.makedirs(OUT, exist_ok=True)


def graph(name):
    return os.path.join(SOURCE, "graphs", name)


def out_dir(name):
    return tempfile.mkdtemp(prefix=name + "_", dir=OUT)


def cli(*args, check=True, cwd=None):
    return subprocess.run([FURROW, *args], capture_output=True, text=True, check=check, cwd=cwd)
