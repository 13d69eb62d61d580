# SPDX-License-Identifier: Apache-2.0
"""python.node: a Python class as a node in a C++ graph, validated like any node."""
import os
import unittest

import numpy as np

import furrow
from support import DATASET, SOURCE, cli, out_dir

EXAMPLE = os.path.join(SOURCE, "examples", "python_vo", "vo_klt_python.yaml")

NODES_PY = '''
import numpy as np
import furrow

SEEN = []


class Probe(furrow.Node):
    """Looks at the images it gets and forwards a number per frame."""
    inputs = {"image": furrow.In("ImageFrame", "camera image")}
    outputs = {"mean": furrow.Out("Scalar", "mean grey level")}
    params = {"gain": furrow.Param(2.0, "multiplier", min=0.0, max=10.0), "every": 1,
              "tags": furrow.Param(["a", "b"], "labels")}

    def open(self):
        SEEN.append(("params", self.params.gain, self.params.every, self.params.tags))

    def process(self, stamp, inputs):
        f = inputs["image"]
        img = f.image
        SEEN.append(("image", stamp, img.flags.writeable, img.ctypes.data, f.image.ctypes.data,
                     img.shape, f.camera))
        return {"mean": furrow.Scalar(self.params.gain * float(img.mean()))}


class Boom(furrow.Node):
    """Fails on the third frame."""
    inputs = {"image": "ImageFrame"}
    outputs = {"out": "Scalar"}

    def open(self):
        self.n = 0

    def process(self, stamp, inputs):
        self.n += 1
        if self.n == 3:
            return {"out": furrow.Scalar(1.0 / (self.n - 3))}
        return {"out": furrow.Scalar(float(self.n))}


class BadPort(furrow.Node):
    inputs = {"image": "ImageFrame"}
    outputs = {"pose": "Pose3D"}


class Wrong(furrow.Node):
    inputs = {"image": "ImageFrame"}
    outputs = {"out": "Scalar"}

    def process(self, stamp, inputs):
        return {"outt": furrow.Scalar(1.0)}
'''


def graph_text(cls, extra="", sink=True):
    lines = [
        "name: py_test",
        f"vars: {{dataset: {DATASET}, out: out}}",
        "nodes:",
        "  - id: data",
        "    type: capture.dataset",
        '    params: {path: "${dataset}", require: [down]}',
        "  - id: probe",
        "    type: python.node",
        f"    params: {{module: nodes.py, class: {cls}{extra}}}",
        "    inputs: {image: data.down}",
    ]
    if sink:
        lines += [
            "  - id: sink",
            "    type: util.csv_sink",
            '    params: {path: "${out}/values.csv"}',
            "    inputs: {in: probe.%s}" % ("mean" if cls == "Probe" else "out"),
        ]
    return "\n".join(lines) + "\n"


class PythonNodes(unittest.TestCase):
    def setUp(self):
        self.dir = out_dir("nodes")
        with open(os.path.join(self.dir, "nodes.py"), "w") as f:
            f.write(NODES_PY)

    def write_graph(self, cls, extra="", sink=True):
        path = os.path.join(self.dir, f"{cls}.yaml")
        with open(path, "w") as f:
            f.write(graph_text(cls, extra, sink))
        return path

    def test_a_python_node_in_a_cpp_graph_on_a_recorded_dataset(self):
        path = self.write_graph("Probe", ", gain: 3.0, tags: [x]")
        g = furrow.Graph(path, vars={"out": self.dir})
        probe = [n for n in g.nodes if n["id"] == "probe"][0]
        self.assertEqual(probe["type"], "python.node")
        self.assertEqual(probe["params"]["gain"], 3.0)
        self.assertEqual(probe["params"]["every"], 1)
        r = g.run(threads=2)
        self.assertTrue(r.ok, r.error)
        import sys
        here = os.path.realpath(os.path.join(self.dir, "nodes.py"))
        mod = [m for n, m in list(sys.modules.items())
               if n.startswith("furrow_user_") and getattr(m, "__file__", None) == here][0]
        self.assertEqual(mod.SEEN[0], ("params", 3.0, 1, ["x"]))
        images = [s for s in mod.SEEN if s[0] == "image"]
        frames = furrow.Dataset(DATASET).streams["down"]["count"]
        self.assertEqual(len(images), frames)
        for _, stamp, writeable, p1, p2, shape, camera in images:
            self.assertFalse(writeable)   # packets are immutable
            self.assertEqual(p1, p2)      # a view of the frame's pixels, not a copy per access
            self.assertEqual(camera, "down")
        self.assertEqual(images[0][1], int(furrow.Dataset(DATASET).stamps("down")[0]))
        with open(os.path.join(self.dir, "values.csv")) as f:
            rows = f.read().splitlines()[1:]
        self.assertEqual(len(rows), frames)
        stamp, _, value = rows[0].split(",")
        first = next(iter(furrow.Dataset(DATASET).frames("down", stop=1)))[1]
        self.assertAlmostEqual(float(value), 3.0 * float(first.mean()), places=6)

    def test_the_cli_checks_describes_and_runs_it(self):
        path = self.write_graph("Probe")
        r = cli("check", path, "--var", "out=" + self.dir)
        self.assertIn("ok (3 nodes", r.stdout)
        r = cli("nodes", "python.node", "--set", "module=nodes.py", "--set", "class=Probe", cwd=self.dir)
        self.assertIn("Looks at the images", r.stdout)
        self.assertIn("image", r.stdout)
        self.assertIn("ImageFrame", r.stdout)
        self.assertIn("gain", r.stdout)
        self.assertIn("[0, 10]", r.stdout)
        r = cli("run", path, "--var", "out=" + self.dir, "--stats")
        self.assertIn("python.node", r.stderr)

    def test_a_python_exception_names_the_node_and_shows_the_traceback(self):
        path = self.write_graph("Boom")
        with self.assertRaises(furrow.RunError) as e:
            furrow.Graph(path, vars={"out": self.dir}).run()
        msg = str(e.exception)
        self.assertIn("node 'probe' (python.node)", msg)
        self.assertIn("Traceback (most recent call last)", msg)
        self.assertIn("ZeroDivisionError", msg)
        self.assertIn("nodes.py", msg)
        self.assertIn("Boom.process()", msg)
        stamps = furrow.Dataset(DATASET).stamps("down")
        self.assertIn("at packet stamp %d ns" % stamps[2], msg)
        # The CLI says the same and fails; the rows done before are on disk.
        r = cli("run", path, "--var", "out=" + self.dir, check=False)
        self.assertEqual(r.returncode, 1)
        self.assertIn("Traceback (most recent call last)", r.stderr)
        self.assertIn("node 'probe' (python.node)", r.stderr)
        self.assertIn('line ', r.stderr)
        # A failed run keeps its rows in values.csv.partial and does not create values.csv
        # (docs/graph_yaml.md "Output files"): an earlier good result would stay untouched.
        self.assertFalse(os.path.exists(os.path.join(self.dir, "values.csv")))
        with open(os.path.join(self.dir, "values.csv.partial")) as f:
            self.assertEqual(len(f.read().splitlines()), 3)  # header + the 2 frames before

    def test_contract_errors_are_found_before_the_run(self):
        with self.assertRaises(furrow.GraphError) as e:
            furrow.Graph(self.write_graph("BadPort", sink=False), vars={"out": self.dir})
        self.assertIn("unknown message type 'Pose3D'", str(e.exception))
        self.assertIn("BadPort.yaml:", str(e.exception))
        with self.assertRaises(furrow.GraphError) as e:
            furrow.Graph(self.write_graph("Probe", ", gain: 11, gian: 1"), vars={"out": self.dir})
        diags = e.exception.diagnostics
        self.assertTrue(any("parameter 'gain'" in d and "Probe.yaml:" in d for d in diags), diags)
        self.assertTrue(any("unknown parameter 'gian'" in d and "did you mean 'gain'" in d for d in diags), diags)
        with self.assertRaises(furrow.GraphError) as e:
            furrow.Graph(self.write_graph("Missing"), vars={"out": self.dir})
        self.assertIn("has no class 'Missing'", str(e.exception))
        self.assertIn("Probe", str(e.exception))  # it lists the classes there are

    def test_an_undeclared_output_is_an_error_naming_the_ports(self):
        with self.assertRaises(furrow.RunError) as e:
            furrow.Graph(self.write_graph("Wrong"), vars={"out": self.dir}).run()
        self.assertIn("no output 'outt' (outputs: out)", str(e.exception))

    def test_files_outside_the_allowed_folders_are_refused(self):
        path = os.path.join(self.dir, "outside.yaml")
        with open(path, "w") as f:
            f.write(graph_text("Probe").replace("module: nodes.py", "module: /usr/lib/python3/dist-packages/numpy/version.py"))
        with self.assertRaises(furrow.GraphError) as e:
            furrow.Graph(path, vars={"out": self.dir})
        self.assertIn("FURROW_PYTHON_PATH", str(e.exception))


class ExampleVo(unittest.TestCase):
    def test_the_python_vo_prototype_replaces_vo_icr(self):
        out_py, out_cpp = out_dir("vo_py"), out_dir("vo_cpp")
        r = furrow.run(EXAMPLE, vars={"dataset": DATASET, "out": out_py}, threads=2)
        self.assertTrue(r.ok, r.error)
        furrow.run(os.path.join(SOURCE, "graphs", "vo_klt_icr.yaml"), vars={"dataset": DATASET, "out": out_cpp})
        gt = os.path.join(DATASET, "groundtruth.tum")
        py = furrow.eval(os.path.join(out_py, "trajectory.tum"), gt)
        cpp = furrow.eval(os.path.join(out_cpp, "trajectory.tum"), gt)
        # The same chain with another motion estimator: both follow the 4 s straight run.
        dist = cpp["association"]["distance_m"]
        self.assertGreater(dist, 1.0)
        self.assertLess(py["aligned_se2"]["ate_m"]["rmse"], 0.05 * dist)
        self.assertLess(cpp["aligned_se2"]["ate_m"]["rmse"], 0.05 * dist)
        stats = {s["id"]: s for s in r.stats}
        self.assertEqual(stats["motion"]["type"], "python.node")
        self.assertEqual(stats["motion"]["calls"], stats["camera.project"]["calls"])


if __name__ == "__main__":
    unittest.main()
