// SPDX-License-Identifier: Apache-2.0
// capture.video: a small lossless video (FFV1 in .avi) written here, read back with stamps from
// a CSV and from the frame rate; missing, unreadable and truncated files give clear errors.
#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "capture/video_node.hpp"
#include "capture_test_util.hpp"
#include "furrow/testing.hpp"

namespace {

using capture_test::contains;
using furrow::capture::VideoNode;
using furrow::msg::ImageFrame;
using furrow::testing::NodeHarness;
namespace fs = std::filesystem;

constexpr int kFrames = 30;

// Frame i: grey level 5 + 8 i with a moving bright square, so frames are told apart.
cv::Mat frame(int i) {
  cv::Mat m(120, 160, CV_8UC3, cv::Scalar::all(5 + 8 * i));
  cv::rectangle(m, cv::Rect(4 * i, 20, 16, 16), cv::Scalar(255, 255, 255), cv::FILLED);
  return m;
}

// Returns "" if this OpenCV cannot write FFV1 (the test then skips).
std::string write_video(const fs::path& dir, const std::string& name = "clip.avi") {
  const std::string path = (dir / name).string();
  cv::VideoWriter w(path, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('F', 'F', 'V', '1'), 30.0,
                    cv::Size(160, 120), true);
  if (!w.isOpened()) return "";
  for (int i = 0; i < kFrames; ++i) w.write(frame(i));
  w.release();
  return path;
}

#define REQUIRE_VIDEO(path) \
  if ((path).empty()) GTEST_SKIP() << "this OpenCV/FFmpeg cannot write FFV1 video"

TEST(CaptureVideo, StampsFromCsv) {
  const auto d = capture_test::fresh_dir("video_csv");
  const std::string path = write_video(d);
  REQUIRE_VIDEO(path);
  std::vector<long long> stamps;
  for (int i = 0; i < kFrames; ++i)
    stamps.push_back(5'000'000'000LL + i * 33'400'000LL + (i % 3) * 1000);
  capture_test::write_stamps(d / "clip.csv", stamps, 100);
  NodeHarness<VideoNode> h("path: " + path + "\ntimestamps: " + (d / "clip.csv").string() +
                           "\ncamera: down");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce());
  const auto out = h.outputs(VideoNode::kImage);
  ASSERT_EQ(out.size(), static_cast<std::size_t>(kFrames));
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_EQ(out[i].stamp(), stamps[i]);
    const auto& f = out[i].get<ImageFrame>();
    EXPECT_EQ(f.index, 100 + i);
    EXPECT_EQ(f.camera, "down");
    // Lossless codec: the content comes back (up to colour conversion rounding).
    cv::Mat diff;
    cv::absdiff(f.image, frame(i), diff);
    EXPECT_LE(cv::norm(diff, cv::NORM_INF), 2.0) << "frame " << i;
  }
}

TEST(CaptureVideo, StampsFromFrameRate) {
  const auto d = capture_test::fresh_dir("video_fps");
  const std::string path = write_video(d);
  REQUIRE_VIDEO(path);
  {
    NodeHarness<VideoNode> h("path: " + path + "\nstart_s: 1.0\ngrey: true");
    ASSERT_TRUE(h.open());
    ASSERT_TRUE(h.produce());
    const auto out = h.outputs(VideoNode::kImage);
    ASSERT_EQ(out.size(), static_cast<std::size_t>(kFrames));
    EXPECT_EQ(out[0].stamp(), 1'000'000'000);
    EXPECT_EQ(out[3].stamp(), 1'100'000'000);  // 30 fps from the container
    EXPECT_EQ(out[3].get<ImageFrame>().image.channels(), 1);
    EXPECT_EQ(h.get().expected_frames(), kFrames);
  }
  {
    NodeHarness<VideoNode> h("path: " + path + "\nfps: 15\nmax_frames: 4");
    ASSERT_TRUE(h.open());
    ASSERT_TRUE(h.produce());
    const auto out = h.outputs(VideoNode::kImage);
    ASSERT_EQ(out.size(), 4u);
    EXPECT_EQ(out[1].stamp(), 66'666'667);
  }
}

TEST(CaptureVideo, MissingAndUnreadableFiles) {
  const auto d = capture_test::fresh_dir("video_bad");
  {
    NodeHarness<VideoNode> h("path: " + (d / "absent.mkv").string());
    const furrow::Status st = h.open();
    ASSERT_FALSE(st);
    EXPECT_TRUE(contains(st.message(), "absent.mkv' does not exist")) << st.message();
  }
  std::ofstream(d / "notes.avi") << "this is not a video\n";
  NodeHarness<VideoNode> h("path: " + (d / "notes.avi").string());
  const furrow::Status st = h.open();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "notes.avi")) << st.message();
}

TEST(CaptureVideo, TimestampFileShorterThanVideo) {
  const auto d = capture_test::fresh_dir("video_short_csv");
  const std::string path = write_video(d);
  REQUIRE_VIDEO(path);
  capture_test::write_stamps(d / "clip.csv", {1, 2, 3});
  NodeHarness<VideoNode> h("path: " + path + "\ntimestamps: " + (d / "clip.csv").string());
  ASSERT_TRUE(h.open());
  const furrow::Status st = h.produce();
  ASSERT_FALSE(st);
  EXPECT_TRUE(contains(st.message(), "frame 3 has no stamp")) << st.message();
  EXPECT_EQ(h.outputs(VideoNode::kImage).size(), 3u);
}

// Cuts a file to half its bytes.
std::string truncate_copy(const std::string& path, const std::string& cut) {
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(cut, std::ios::binary)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  return cut;
}

// AVI keeps its index at the end: a half file does not open at all.
TEST(CaptureVideo, TruncatedAviFailsInOpen) {
  const auto d = capture_test::fresh_dir("video_truncated_avi");
  const std::string path = write_video(d);
  REQUIRE_VIDEO(path);
  const std::string cut = truncate_copy(path, (d / "cut.avi").string());
  NodeHarness<VideoNode> h("path: " + cut);
  const furrow::Status st = h.open();
  if (st) {
    const furrow::Status run = h.produce();
    ASSERT_FALSE(run) << "a half video must not end silently";
    EXPECT_TRUE(contains(run.message(), "cut.avi")) << run.message();
    return;
  }
  EXPECT_TRUE(contains(st.message(), "cut.avi")) << st.message();
  std::printf("truncated avi: %s\n", st.message().c_str());
}

// Matroska streams: a half file opens and plays until the cut.
TEST(CaptureVideo, TruncatedMkvIsAnErrorOrACountedEnd) {
  const auto d = capture_test::fresh_dir("video_truncated_mkv");
  const std::string path = write_video(d, "clip.mkv");
  REQUIRE_VIDEO(path);
  const std::string cut = truncate_copy(path, (d / "cut.mkv").string());
  std::vector<long long> stamps;
  for (int i = 0; i < kFrames; ++i) stamps.push_back(i * 33'000'000LL);
  capture_test::write_stamps(d / "clip.csv", stamps);
  const std::string with_stamps = "path: " + cut + "\ntimestamps: " + (d / "clip.csv").string();
  {
    NodeHarness<VideoNode> h(with_stamps);
    ASSERT_TRUE(h.open());
    const furrow::Status st = h.produce();
    ASSERT_FALSE(st) << "a half video must not end silently ("
                     << h.outputs(VideoNode::kImage).size() << " frames read)";
    EXPECT_TRUE(contains(st.message(), "cut.mkv")) << st.message();
    EXPECT_TRUE(contains(st.message(), "truncated")) << st.message();
    EXPECT_TRUE(contains(st.message(), "frame ")) << st.message();
    std::printf("truncated mkv: %s\n", st.message().c_str());
  }
  NodeHarness<VideoNode> h(with_stamps + "\nallow_truncated: true");
  ASSERT_TRUE(h.open());
  ASSERT_TRUE(h.produce());
  const auto n = static_cast<std::int64_t>(h.outputs(VideoNode::kImage).size());
  EXPECT_GT(n, 0);
  EXPECT_LT(n, kFrames);
  EXPECT_EQ(h.counters().at("missing_frames"), kFrames - n);
}

}  // namespace
