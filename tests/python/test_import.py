# SPDX-License-Identifier: Apache-2.0
import unittest

import numpy as np

import furrow


class Import(unittest.TestCase):
    def test_module_and_plugins(self):
        self.assertEqual(furrow.ABI_MAJOR, 3)
        self.assertIn("Pose2D", furrow.MESSAGE_TYPES)
        self.assertIn("ImageFrame", furrow.MESSAGE_TYPES)
        types = {t["type"] for t in furrow.node_types()}
        for t in ("python.node", "vo.klt", "fusion.ekf", "capture.dataset"):
            self.assertIn(t, types)
        self.assertEqual(furrow.plugin_errors(), [])
        self.assertIn("Parameters:", furrow.describe("vo.klt"))

    def test_messages_are_immutable(self):
        p = furrow.Pose2D(x=1.0, y=2.0, theta=0.5, covariance=np.eye(3))
        self.assertEqual((p.x, p.y, p.theta), (1.0, 2.0, 0.5))
        with self.assertRaises(AttributeError):
            p.x = 3.0
        with self.assertRaises(ValueError):
            p.covariance[0, 0] = 7.0  # a read-only view
        with self.assertRaises(TypeError):
            furrow.Pose2D(z=1.0)  # unknown field

    def test_image_frame_copies_what_python_made(self):
        a = np.arange(20, dtype=np.uint8).reshape(4, 5)
        f = furrow.ImageFrame(a, camera="down", index=3)
        a[0, 0] = 99  # the packet must not change with the array it was made from
        self.assertEqual(int(f.image[0, 0]), 0)
        self.assertFalse(f.image.flags.writeable)
        self.assertEqual(f.image.shape, (4, 5))
        # Two reads are views of the same pixels, not copies.
        self.assertEqual(f.image.ctypes.data, f.image.ctypes.data)
        colour = furrow.ImageFrame(np.zeros((2, 3, 3), np.uint8))
        self.assertEqual(colour.image.shape, (2, 3, 3))

    def test_flow_field_arrays(self):
        f = furrow.FlowField(prev=[[0, 0], [1, 1]], cur=[[0.5, 0], [1.5, 1]], confidence=0.7)
        self.assertEqual(len(f), 2)
        np.testing.assert_allclose(f.cur - f.prev, [[0.5, 0], [0.5, 0]])
        with self.assertRaises(ValueError):
            furrow.FlowField(prev=[[0, 0]], cur=[[0, 0], [1, 1]])

    def test_ground_flow_is_its_own_type(self):
        # Metres on the ground: no image_size, and a type name of its own for port checks.
        g = furrow.GroundFlow(prev=[[0.76, 0.0]], cur=[[0.75, 0.0]], camera="down", dt=0.033)
        self.assertIn("GroundFlow", furrow.MESSAGE_TYPES)
        self.assertFalse(hasattr(g, "image_size"))
        self.assertEqual(g.camera, "down")
        np.testing.assert_allclose(g.prev - g.cur, [[0.01, 0.0]], atol=1e-6)
        with self.assertRaisesRegex(ValueError, "GroundFlow: prev and cur"):
            furrow.GroundFlow(prev=[[0, 0]], cur=[[0, 0], [1, 1]])


if __name__ == "__main__":
    unittest.main()
