# SPDX-License-Identifier: Apache-2.0
import os
import unittest

import furrow
from support import DATASET, graph, out_dir


class Graphs(unittest.TestCase):
    def test_vars_and_sets_then_run_with_stats(self):
        out = out_dir("graph")
        g = furrow.Graph(graph("vo_klt_icr.yaml"), vars={"dataset": DATASET, "out": out},
                         set={"flow.max_features": 120, "motion.heading": "thesis"})
        nodes = {n["id"]: n for n in g.nodes}
        self.assertEqual(nodes["flow"]["params"]["max_features"], 120)
        self.assertEqual(nodes["motion"]["params"]["heading"], "thesis")
        self.assertEqual(g.vars["out"], out)
        self.assertIn(("flow.flow", "camera.project.flow", "FlowField"), g.edges)
        r = g.run(threads=2)
        self.assertTrue(r.ok, r.error)
        stats = {s["id"]: s for s in r.stats}
        frames = furrow.Dataset(DATASET).streams["down"]["count"]
        self.assertEqual(stats["flow"]["calls"], frames)
        self.assertGreater(stats["flow"]["p50_us"], 0.0)
        self.assertIn("wall time", r.table)
        with open(os.path.join(out, "trajectory.tum")) as f:
            self.assertGreater(len([l for l in f if not l.startswith("#")]), frames // 2)

    def test_live_mode(self):
        out = out_dir("live")
        r = furrow.run(graph("vo_klt_icr.yaml"), vars={"dataset": DATASET, "out": out},
                       mode="live", realtime=0, threads=2)
        self.assertTrue(r.ok, r.error)
        self.assertTrue(os.path.exists(os.path.join(out, "trajectory.tum")))

    def test_invalid_graph_lists_every_problem_with_its_place(self):
        with self.assertRaises(furrow.GraphError) as e:
            furrow.Graph(graph("vo_klt_icr.yaml"), vars={"dataset": DATASET, "out": out_dir("bad")},
                         set={"flow.max_featurez": 1, "camera.project.height": -1})
        diags = e.exception.diagnostics
        self.assertEqual(len(diags), 2, diags)
        self.assertTrue(any("did you mean 'max_features'" in d for d in diags), diags)
        self.assertTrue(all("vo_klt_icr.yaml:" in d or "--set" in d for d in diags), diags)

    def test_failed_run_raises_with_the_node(self):
        g = furrow.Graph(graph("vo_klt_icr.yaml"),
                         vars={"dataset": DATASET + "_missing", "out": out_dir("fail")})
        with self.assertRaises(furrow.RunError) as e:
            g.run()
        self.assertIn("node 'data' (capture.dataset)", str(e.exception))
        r = g.run(check=False)
        self.assertFalse(r.ok)
        self.assertIn("capture.dataset", r.error)


if __name__ == "__main__":
    unittest.main()
