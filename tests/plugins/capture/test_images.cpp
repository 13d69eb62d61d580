// SPDX-License-Identifier: Apache-2.0
// capture.images: a folder/glob of images + timestamp file, and its error cases.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "capture/images_node.hpp"
#include "capture_test_util.hpp"
#include "furrow/testing.hpp"

namespace {

using capture_test::contains;
using furrow::capture::ImagesNode;
using furrow::msg::ImageFrame;
using furrow::testing::NodeHarness;

// n grey 32x24 PNGs whose pixels equal their number.
std::filesystem::path make_sequence(const std::string& name, int n) {
  const auto d = capture_test::fresh_dir(name);
  for (int i = 0; i < n; ++i) {
    char file[32];
    std::snprintf(file, sizeof file, "frame_%03d.png", i);
    cv::imwrite((d / file).string(), cv::Mat(24, 32, CV_8UC1, cv::Scalar(10 + i)));
  }
  return d;
}

TEST(CaptureImages, EmitsEveryImageWithItsStamp) {
  const auto d = make_sequence("images_ok", 5);
  capture_test::write_stamps(d / "stamps.csv", {1000, 34000, 67000, 100000, 133000}, 20);
  NodeHarness<ImagesNode> h("path: " + (d / "*.png").string() + "\ntimestamps: " +
                            (d / "stamps.csv").string() + "\ncamera: down\ncolor: grey");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce());
  const auto out = h.outputs(ImagesNode::kImage);
  ASSERT_EQ(out.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    const auto& f = out[i].get<ImageFrame>();
    EXPECT_EQ(f.camera, "down");
    EXPECT_EQ(f.index, 20 + i);
    EXPECT_EQ(f.image.at<std::uint8_t>(3, 3), 10 + i);
  }
  EXPECT_EQ(out[3].stamp(), 100000);
}

TEST(CaptureImages, FolderAndFpsStamps) {
  const auto d = make_sequence("images_fps", 3);
  NodeHarness<ImagesNode> h("path: " + d.string() + "\nfps: 10\nstart_s: 2");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce());
  const auto out = h.outputs(ImagesNode::kImage);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].stamp(), 2'200'000'000);
}

TEST(CaptureImages, CorruptImageInTheMiddleNamesFileAndFrame) {
  const auto d = make_sequence("images_corrupt", 5);
  std::ofstream(d / "frame_002.png", std::ios::binary | std::ios::trunc) << "\x89PNG garbage";
  capture_test::write_stamps(d / "stamps.csv", {1, 2, 3, 4, 5});
  const std::string params =
      "path: " + (d / "*.png").string() + "\ntimestamps: " + (d / "stamps.csv").string();
  {
    NodeHarness<ImagesNode> h(params);
    ASSERT_TRUE(h.open());
    const furrow::Status st = h.produce();
    ASSERT_FALSE(st);
    EXPECT_TRUE(contains(st.message(), "frame_002.png")) << st.message();
    EXPECT_TRUE(contains(st.message(), "frame 2")) << st.message();
    EXPECT_EQ(h.outputs(ImagesNode::kImage).size(), 2u);
  }
  {
    NodeHarness<ImagesNode> h(params + "\nskip_corrupt: true");
    ASSERT_TRUE(h.open());
    ASSERT_TRUE(h.produce());
    const auto out = h.outputs(ImagesNode::kImage);
    ASSERT_EQ(out.size(), 4u);
    EXPECT_EQ(out[2].stamp(), 4);  // frame 3 keeps its own stamp
    EXPECT_EQ(h.counters().at("skipped_corrupt"), 1);
    EXPECT_EQ(h.warnings().size(), 1u);
  }
}

TEST(CaptureImages, SizeChangeIsAnError) {
  const auto d = make_sequence("images_size", 3);
  cv::imwrite((d / "frame_001.png").string(), cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)));
  NodeHarness<ImagesNode> h("path: " + d.string() + "\nfps: 30");
  ASSERT_TRUE(h.open());
  const furrow::Status st = h.produce();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "frame_001.png' (frame 1) is 10x10")) << st.message();
}

TEST(CaptureImages, TimestampFileShorterThanImages) {
  const auto d = make_sequence("images_short", 4);
  capture_test::write_stamps(d / "stamps.csv", {1, 2, 3});
  NodeHarness<ImagesNode> h("path: " + (d / "*.png").string() +
                            "\ntimestamps: " + (d / "stamps.csv").string());
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "stamps.csv' has 3 rows but 4 images")) << st.message();
  EXPECT_TRUE(contains(st.message(), "frame_003.png")) << st.message();
}

TEST(CaptureImages, NonMonotonicStamps) {
  const auto d = make_sequence("images_nonmono", 3);
  capture_test::write_stamps(d / "stamps.csv", {10, 30, 20});
  NodeHarness<ImagesNode> h("path: " + (d / "*.png").string() +
                            "\ntimestamps: " + (d / "stamps.csv").string());
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "line 4")) << st.message();
  EXPECT_TRUE(contains(st.message(), "not increasing")) << st.message();
}

TEST(CaptureImages, NoImagesOrNoStamps) {
  const auto d = capture_test::fresh_dir("images_none");
  {
    NodeHarness<ImagesNode> h("path: " + (d / "*.png").string() + "\nfps: 30");
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_TRUE(contains(st.message(), "no images match")) << st.message();
  }
  const auto s = make_sequence("images_nostamps", 2);
  NodeHarness<ImagesNode> h("path: " + s.string());
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "timestamps")) << st.message();
}

TEST(CaptureImages, StopsWhenAsked) {
  const auto d = make_sequence("images_stop", 4);
  NodeHarness<ImagesNode> h("path: " + d.string() + "\nfps: 30");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce(1));
  h.request_stop();
  ASSERT_TRUE(h.produce());
  EXPECT_EQ(h.outputs(ImagesNode::kImage).size(), 1u);
}

}  // namespace
