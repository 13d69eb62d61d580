// SPDX-License-Identifier: Apache-2.0
// capture.camera / capture.stereo_camera without a camera (CI): open() fails naming the device.
#include <gtest/gtest.h>

#include "capture/camera_node.hpp"
#include "capture/stereo_camera_node.hpp"
#include "capture_test_util.hpp"
#include "furrow/testing.hpp"

namespace {

using capture_test::contains;
using furrow::capture::CameraNode;
using furrow::capture::StereoCameraNode;
using furrow::testing::NodeHarness;

TEST(CaptureCamera, NoCameraFailsNamingTheDevice) {
  for (const char* dev : {"97", "/dev/video97"}) {
    NodeHarness<CameraNode> h(std::string("device: \"") + dev + "\"");
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_TRUE(contains(st.message(), "/dev/video97")) << st.message();
    EXPECT_TRUE(contains(st.message(), "does not exist")) << st.message();
    EXPECT_TRUE(h.close());
  }
}

TEST(CaptureCamera, NotACaptureDevice) {
  NodeHarness<CameraNode> h("device: /dev/null");
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "/dev/null")) << st.message();
}

TEST(CaptureCamera, BadParameters) {
  {
    NodeHarness<CameraNode> h("device: \"\"");
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_TRUE(contains(st.message(), "device is empty")) << st.message();
  }
  NodeHarness<CameraNode> h("device: \"97\"\nfourcc: MJPEG");
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "fourcc")) << st.message();
}

TEST(CaptureStereoCamera, NoCamerasFailNamingTheDevice) {
  NodeHarness<StereoCameraNode> h("left_device: /dev/video97\nright_device: /dev/video98");
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "left: camera device /dev/video97")) << st.message();
  NodeHarness<StereoCameraNode> same("left_device: \"3\"\nright_device: /dev/video3");
  const furrow::Status st2 = same.open();
  ASSERT_FALSE(st2);
  EXPECT_TRUE(contains(st2.message(), "both /dev/video3")) << st2.message();
}

}  // namespace
