# SPDX-License-Identifier: Apache-2.0
import json
import os
import unittest

import furrow
from support import DATASET, cli, graph, out_dir


class Eval(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.out = out_dir("eval")
        furrow.run(graph("vo_klt_icr.yaml"), vars={"dataset": DATASET, "out": cls.out})
        cls.est = os.path.join(cls.out, "trajectory.tum")
        cls.gt = os.path.join(DATASET, "groundtruth.tum")

    def cli_json(self, *extra):
        path = os.path.join(self.out, "cli_%d.json" % len(extra))
        cli("eval", "--est", self.est, "--gt", self.gt, "--json", path, *extra)
        with open(path) as f:
            return json.load(f)

    def test_same_numbers_as_the_cli_to_the_last_digit(self):
        self.assertEqual(furrow.eval(self.est, self.gt), self.cli_json())

    def test_options_too(self):
        self.assertEqual(furrow.eval(self.est, self.gt, align="none", segments=[1, 2], tolerance=0.05),
                         self.cli_json("--align", "none", "--segments", "1,2", "--tolerance", "0.05"))

    def test_errors_name_the_file(self):
        with self.assertRaises(furrow.EvalError) as e:
            furrow.eval(self.est + ".missing", self.gt)
        self.assertIn("trajectory.tum.missing", str(e.exception))


if __name__ == "__main__":
    unittest.main()
