# SPDX-License-Identifier: Apache-2.0
"""The core math on numpy arrays: the nodes' own code."""
import math
import unittest

import numpy as np

import furrow


def texture(h=240, w=320, seed=3):
    rng = np.random.default_rng(seed)
    base = rng.random((h // 4 + 2, w // 4 + 2))
    img = np.kron(base, np.ones((4, 4)))[:h, :w]
    return (img * 200 + 20).astype(np.uint8)


class VisualOdometry(unittest.TestCase):
    def test_phase_correlation_finds_a_shift(self):
        a = texture()
        b = np.roll(a, (-2, 3), axis=(0, 1))  # content moves 3 px right, 2 px up
        s = furrow.vo.phase_correlate(a, b, window="none")
        self.assertTrue(s["valid"])
        self.assertAlmostEqual(s["dx"], 3.0, delta=0.25)
        self.assertAlmostEqual(s["dy"], -2.0, delta=0.25)
        with self.assertRaises(TypeError):
            furrow.vo.phase_correlate(a, b, windw="none")

    def test_klt_tracks_a_translation(self):
        t = furrow.vo.KltTracker(max_features=150)
        a = texture(seed=5)
        first = t.process(a)
        self.assertTrue(first["reset"])
        self.assertEqual(len(first["cur"]), 0)
        f = t.process(np.roll(a, (1, 4), axis=(0, 1)))
        self.assertGreater(len(f["cur"]), 30)
        d = np.median(f["cur"] - f["prev"], axis=0)
        np.testing.assert_allclose(d, [4.0, 1.0], atol=0.2)

    def test_icr_of_a_rotation(self):
        rng = np.random.default_rng(1)
        p = rng.uniform(-0.2, 0.2, (60, 2)) + [0.75, 0.0]
        th, c = 0.05, np.array([0.0, 2.0])  # turning about a point 2 m to the left
        R = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
        q = (p - c) @ R.T + c
        e = furrow.vo.estimate_icr(p, q)
        self.assertTrue(e["valid"])
        self.assertAlmostEqual(e["dtheta"], th, places=6)
        np.testing.assert_allclose(e["centre"], c, atol=1e-6)


class Fusion(unittest.TestCase):
    def test_ekf_predict_update_and_gate(self):
        f = furrow.fusion.Ekf(pose=[5.0, 0.0, 0.0], covariance=np.diag([0.01, 0.01, 0.001]))
        self.assertEqual(f.predict(1.0, 0.0, np.diag([1e-4, 1e-5])), "ok")
        np.testing.assert_allclose(f.mean, [6.0, 0.0, 0.0])
        R = np.diag([0.05 ** 2, 0.005 ** 2])
        z = furrow.fusion.measurement_model(f.mean)
        ok = f.update(z[0] + 0.02, z[1], R)
        self.assertTrue(ok["accepted"])
        self.assertLess(ok["nis"], furrow.fusion.chi_square_threshold(0.95, 2))
        far = f.update(z[0] + 3.0, z[1], R)
        self.assertFalse(far["accepted"])
        self.assertEqual(far["status"], "rejected_gate")
        self.assertGreater(far["nis"], furrow.fusion.chi_square_threshold(0.95, 2))
        self.assertAlmostEqual(furrow.fusion.chi_square_threshold(0.95, 2), -2 * math.log(0.05), places=9)


class Stereo(unittest.TestCase):
    def test_range_from_disparity(self):
        r = furrow.stereo.range_bearing(disparity=28.0, u_left=319.5 + 14, u_right=319.5 - 14,
                                        focal_px=700.0, baseline_m=0.4)
        self.assertTrue(r["valid"], r["reason"])
        self.assertAlmostEqual(r["depth"], 700 * 0.4 / 28.0, places=9)
        self.assertEqual(r["covariance"].shape, (2, 2))
        self.assertFalse(furrow.stereo.range_bearing(disparity=-5.0, u_left=0, u_right=5)["valid"])


if __name__ == "__main__":
    unittest.main()
