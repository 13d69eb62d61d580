# SPDX-License-Identifier: Apache-2.0
import unittest

import numpy as np

import furrow
from support import DATASET


class Datasets(unittest.TestCase):
    def setUp(self):
        self.ds = furrow.Dataset(DATASET)

    def test_info(self):
        self.assertIn("down", self.ds.streams)
        self.assertIn("stereo", self.ds.streams)
        self.assertEqual(self.ds.streams["down"]["kind"], "image")
        self.assertIsNotNone(self.ds.station)
        self.assertIn("down", self.ds.cameras)

    def test_stamps_and_frames(self):
        stamps = self.ds.stamps("down")
        self.assertEqual(stamps.dtype, np.int64)
        self.assertEqual(len(stamps), self.ds.streams["down"]["count"])
        self.assertTrue(np.all(np.diff(stamps) > 0))
        frames = list(self.ds.frames("down", stop=4, step=2))
        self.assertEqual([s for s, _ in frames], [int(stamps[0]), int(stamps[2])])
        image = frames[0][1]
        self.assertEqual(image.dtype, np.uint8)
        self.assertEqual(image.shape[:2], (240, 320))
        self.assertFalse(image.flags.writeable)
        self.assertGreater(float(image.std()), 1.0)  # a textured ground, not a blank buffer

    def test_stereo_and_messages(self):
        stamp, left, right = next(iter(self.ds.frames("stereo", stop=1)))
        self.assertEqual(left.shape, right.shape)
        stamp2, frame = next(iter(self.ds.messages("down", stop=1)))
        self.assertIsInstance(frame, furrow.ImageFrame)
        self.assertEqual(frame.camera, "down")
        self.assertEqual(stamp2, int(self.ds.stamps("down")[0]))

    def test_groundtruth_matches_the_file(self):
        gt = self.ds.groundtruth()
        tum = furrow.read_tum(DATASET + "/groundtruth.tum")
        np.testing.assert_array_equal(gt["t"], tum["t"])
        np.testing.assert_allclose(gt["x"], tum["x"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(gt["theta"], tum["theta"], rtol=0, atol=1e-9)
        self.assertEqual(len(self.ds.servo()["t"]), self.ds.streams["servo"]["count"])

    def test_calibration(self):
        c = self.ds.calibration("down")
        self.assertEqual(c["camera_matrix"].shape, (3, 3))
        self.assertGreater(c["camera_matrix"][0, 0], 0)

    def test_missing_stream(self):
        with self.assertRaises(KeyError):
            self.ds.stamps("front_missing")


if __name__ == "__main__":
    unittest.main()
