// SPDX-License-Identifier: Apache-2.0
// Dataset folders: record -> capture.dataset round trip (bit-exact images and stamps), every bad
// input case with its error, skip_corrupt, the TUM sink, atomic folder creation, flat replay
// memory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <tuple>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "furrow/testing.hpp"
#include "io/capture_dataset.hpp"
#include "io/dataset.hpp"
#include "io/record.hpp"
#include "io/tum_sink.hpp"
#include "sanitizer.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;
using furrow::Packet;
using furrow::Status;
using furrow::io::CaptureDataset;
using furrow::io::Record;
using furrow::io::TumSink;
using furrow::testing::NodeHarness;
namespace msg = furrow::msg;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path p =
      fs::temp_directory_path() / ("furrow_io_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

cv::Mat noise_image(int w, int h, int type, int seed) {
  cv::Mat m(h, w, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  return m;
}

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

struct Recorded {
  std::vector<std::int64_t> stamps;
  std::vector<cv::Mat> down, left, right;
  std::vector<msg::Pose2D> poses;
  std::vector<msg::ServoCommand> servos;
  std::vector<msg::ActuatorCommand> cmds;
};

// Records `n` frames of every stream with io.record into `dir`.
Recorded record_dataset(const fs::path& dir, int n, int w = 64, int h = 48) {
  Recorded r;
  NodeHarness<Record> rec("path: '" + dir.string() + "'");
  EXPECT_TRUE(rec.open());
  for (int i = 0; i < n; ++i) {
    const std::int64_t t = 1'000'000'000LL + i * 33'333'333LL + (i % 3);  // odd ns survive
    r.stamps.push_back(t);
    msg::ImageFrame f{"down", i, noise_image(w, h, CV_8UC1, i)};
    r.down.push_back(f.image);
    rec.push(Record::kDown, t, f);
    msg::ImagePair pair;
    pair.left = {"stereo/left", i, noise_image(w, h, CV_8UC3, 100 + i)};
    pair.right = {"stereo/right", i, noise_image(w, h, CV_8UC3, 200 + i)};
    r.left.push_back(pair.left.image);
    r.right.push_back(pair.right.image);
    rec.push(Record::kStereo, t, pair);
    msg::Pose2D p;
    p.x = 0.1 * i + 1e-13;
    p.y = -0.37 * i;
    p.theta = std::remainder(0.3 * i, 2 * M_PI);
    r.poses.push_back(p);
    rec.push(Record::kGroundtruth, t, p);
    msg::ServoCommand s{-0.7 + 0.01 * i, -0.71 + 0.01 * i};
    r.servos.push_back(s);
    rec.push(Record::kServo, t, s);
    msg::ActuatorCommand c;
    c.throttle = 0.8;
    c.main_clutch = 1;
    c.brake = 0;
    c.right_clutch = i % 2;
    c.gear = 3;
    r.cmds.push_back(c);
    rec.push(Record::kActuators, t, c);
  }
  EXPECT_TRUE(rec.run());
  const Status st = rec.close();
  EXPECT_TRUE(st) << st.message();
  return r;
}

std::string replay_error(const std::string& params) {
  NodeHarness<CaptureDataset> cap(params);
  Status st = cap.open();
  if (!st) return st.message();
  st = cap.produce();
  return st ? std::string() : st.message();
}

bool bit_equal(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

}  // namespace

TEST(IoDataset, TumTimeIsExact) {
  for (std::int64_t t : {0LL, 1LL, 999'999'999LL, 1'000'000'000LL, 1'234'567'890'123LL, -5LL}) {
    const auto back = furrow::io::parse_tum_time(furrow::io::format_tum_time(t));
    ASSERT_TRUE(back);
    EXPECT_EQ(*back, t);
  }
  EXPECT_EQ(furrow::io::format_tum_time(1'500'000'000LL), "1.500000000");
}

// Stamps beyond int64 nanoseconds are errors naming the file and line, not wrapped values (the
// seconds-to-ns arithmetic overflowed; found by fuzz_dataset).
TEST(IoDataset, TumTimeOutOfRangeIsAnErrorNotAWrappedStamp) {
  for (const char* t : {"99999999999.5", "-9223372036.854775808", "1e300", "-1e11"}) {
    EXPECT_FALSE(furrow::io::parse_tum_time(t)) << t;
  }
  EXPECT_EQ(furrow::io::parse_tum_time("4000000000.000000001"), 4'000'000'000'000'000'001LL);
  const fs::path dir = fs::temp_directory_path() / ("furrow_tum_range_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "groundtruth.tum") << "0.5 0 0 0 0 0 0 1\n99999999999.5 0 0 0 0 0 0 1\n";
  furrow::io::RecordStreamReader r;
  ASSERT_TRUE(r.open(dir / "groundtruth.tum", furrow::io::RecordStreamReader::Kind::kGroundtruth));
  std::int64_t stamp = 0;
  furrow::msg::Pose2D pose;
  ASSERT_TRUE(r.next(stamp, &pose, nullptr, nullptr));
  const furrow::Status s = r.next(stamp, &pose, nullptr, nullptr);
  EXPECT_FALSE(s.is_ok());
  EXPECT_NE(s.message().find("groundtruth.tum:2"), std::string::npos) << s.message();
  fs::remove_all(dir);
}

TEST(IoDataset, RecordThenReplayIsBitExact) {
  const fs::path root = temp_dir("roundtrip");
  const fs::path dir = root / "ds";
  const Recorded r = record_dataset(dir, 12);
  ASSERT_TRUE(fs::exists(dir / "dataset.yaml"));
  EXPECT_FALSE(fs::exists(root / "ds.partial"));
  std::string err;
  const auto info = furrow::io::read_dataset_info(dir, &err);
  ASSERT_TRUE(info) << err;
  EXPECT_EQ(info->streams.size(), 5u);

  NodeHarness<CaptureDataset> cap("path: '" + dir.string() +
                                  "'\nrequire: [down, stereo, groundtruth, servo, actuators]");
  ASSERT_TRUE(cap.open());
  const Status st = cap.produce();
  ASSERT_TRUE(st) << st.message();
  const auto down = cap.outputs(CaptureDataset::kDown);
  const auto stereo = cap.outputs(CaptureDataset::kStereo);
  const auto gt = cap.outputs(CaptureDataset::kGroundtruth);
  const auto servo = cap.outputs(CaptureDataset::kServo);
  const auto act = cap.outputs(CaptureDataset::kActuators);
  EXPECT_TRUE(cap.outputs(CaptureDataset::kFront).empty());  // absent stream never emits
  ASSERT_EQ(down.size(), r.stamps.size());
  ASSERT_EQ(stereo.size(), r.stamps.size());
  ASSERT_EQ(gt.size(), r.stamps.size());
  ASSERT_EQ(servo.size(), r.stamps.size());
  ASSERT_EQ(act.size(), r.stamps.size());
  for (std::size_t i = 0; i < r.stamps.size(); ++i) {
    EXPECT_EQ(down[i].stamp(), r.stamps[i]);
    EXPECT_EQ(stereo[i].stamp(), r.stamps[i]);
    EXPECT_EQ(gt[i].stamp(), r.stamps[i]);
    EXPECT_EQ(servo[i].stamp(), r.stamps[i]);
    EXPECT_EQ(act[i].stamp(), r.stamps[i]);
    const auto& f = down[i].get<msg::ImageFrame>();
    EXPECT_EQ(f.camera, "down");
    EXPECT_EQ(f.index, static_cast<std::int64_t>(i));
    EXPECT_TRUE(bit_equal(f.image, r.down[i])) << "down frame " << i;
    const auto& p = stereo[i].get<msg::ImagePair>();
    EXPECT_TRUE(bit_equal(p.left.image, r.left[i])) << "left frame " << i;
    EXPECT_TRUE(bit_equal(p.right.image, r.right[i])) << "right frame " << i;
    const auto& pose = gt[i].get<msg::Pose2D>();
    EXPECT_EQ(pose.x, r.poses[i].x);
    EXPECT_EQ(pose.y, r.poses[i].y);
    EXPECT_NEAR(pose.theta, r.poses[i].theta, 1e-14);  // through the yaw quaternion
    EXPECT_EQ(servo[i].get<msg::ServoCommand>().pan_angle, r.servos[i].pan_angle);
    EXPECT_EQ(servo[i].get<msg::ServoCommand>().applied_pan_angle, r.servos[i].applied_pan_angle);
    const auto& c = act[i].get<msg::ActuatorCommand>();
    EXPECT_EQ(c.right_clutch, r.cmds[i].right_clutch);
    EXPECT_EQ(c.brake, r.cmds[i].brake);
    EXPECT_EQ(c.gear, 3);
  }
  fs::remove_all(root);
}

// The geometry a recording's graphs need travels with it: camera mountings and the station pose
// given as parameters, or copied from the dataset being replayed (parameters win).
TEST(IoDataset, RecordWritesMountingsAndStation) {
  const fs::path root = temp_dir("mountings");
  const msg::ImageFrame frame{"down", 0, cv::Mat(8, 8, CV_8UC1, cv::Scalar(7))};
  {
    NodeHarness<Record> rec("path: '" + (root / "a").string() +
                            "'\ndown_mount: [0.75, 0.0, 0.6, 1.5707963267948966, 0.0]"
                            "\nstation: [0.5, -0.25, 0.1, 1.2, 0.4]");
    ASSERT_TRUE(rec.open());
    rec.push(Record::kDown, 1000, frame);
    ASSERT_TRUE(rec.run());
    ASSERT_TRUE(rec.close());
  }
  std::string err;
  const auto a = furrow::io::read_dataset_info(root / "a", &err);
  ASSERT_TRUE(a) << err;
  ASSERT_EQ(a->cameras.count("down"), 1u);
  EXPECT_DOUBLE_EQ(a->cameras.at("down").x, 0.75);
  EXPECT_DOUBLE_EQ(a->cameras.at("down").z, 0.6);
  EXPECT_NEAR(a->cameras.at("down").pitch_down_rad, M_PI / 2, 1e-12);
  ASSERT_TRUE(a->station.has_value());
  EXPECT_DOUBLE_EQ(a->station->x, 0.5);
  EXPECT_DOUBLE_EQ(a->station->y, -0.25);
  EXPECT_DOUBLE_EQ(a->station->theta, 0.1);
  EXPECT_DOUBLE_EQ(a->station->mount_height_m, 1.2);
  EXPECT_DOUBLE_EQ(a->station->baseline_m, 0.4);

  {  // Re-recording a replay: copied from "a", the forward camera added by parameter.
    NodeHarness<Record> rec("path: '" + (root / "b").string() + "'\ninfo_from: '" +
                            (root / "a").string() +
                            "'\nfront_mount: [1.1, 0.0, 1.0, 0.3, 0.0]");
    ASSERT_TRUE(rec.open());
    rec.push(Record::kDown, 1000, frame);
    ASSERT_TRUE(rec.run());
    ASSERT_TRUE(rec.close());
  }
  const auto b = furrow::io::read_dataset_info(root / "b", &err);
  ASSERT_TRUE(b) << err;
  EXPECT_DOUBLE_EQ(b->cameras.at("down").x, 0.75);
  EXPECT_DOUBLE_EQ(b->cameras.at("front").pitch_down_rad, 0.3);
  ASSERT_TRUE(b->station.has_value());
  EXPECT_DOUBLE_EQ(b->station->mount_height_m, 1.2);

  // Bad input names the parameter and leaves no folder behind.
  NodeHarness<Record> bad("path: '" + (root / "c").string() + "'\ndown_mount: [0.75, 0.6]");
  const Status st = bad.open();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("down_mount"), std::string::npos) << st.message();
  EXPECT_FALSE(fs::exists(root / "c"));
  EXPECT_FALSE(fs::exists(root / "c.partial"));
  NodeHarness<Record> flat("path: '" + (root / "e").string() +
                           "'\nstation: [0, 0, 0, 1.0, 0.0]");
  const Status st3 = flat.open();
  ASSERT_FALSE(st3);
  EXPECT_NE(st3.message().find("baseline must be > 0"), std::string::npos) << st3.message();
  NodeHarness<Record> nofrom("path: '" + (root / "d").string() + "'\ninfo_from: '" +
                             (root / "nope").string() + "'");
  const Status st2 = nofrom.open();
  ASSERT_FALSE(st2);
  EXPECT_NE(st2.message().find("info_from"), std::string::npos) << st2.message();
  fs::remove_all(root);
}

// util.csv_sink writes the values of the command types a dataset replays (what a controller log
// needs), checked against what io.record wrote. Runs a real graph with the built plugins.
TEST(IoDataset, CsvSinkWritesServoAndActuatorValues) {
  furrow::NodeRegistry registry;
  registry.load_default_path();
  if (!registry.find("util.csv_sink") || !registry.find("capture.dataset")) {
    GTEST_SKIP() << "util or io plugin not built";
  }
  const fs::path root = temp_dir("csv_sink");
  const Recorded r = record_dataset(root / "ds", 4);
  const std::string yaml = "nodes:\n"
                           "  - id: data\n    type: capture.dataset\n"
                           "    params: {path: '" + (root / "ds").string() + "', streams: [servo, actuators]}\n"
                           "  - id: servo\n    type: util.csv_sink\n"
                           "    params: {path: '" + (root / "servo.csv").string() + "'}\n"
                           "    inputs: {in: data.servo}\n"
                           "  - id: act\n    type: util.csv_sink\n"
                           "    params: {path: '" + (root / "act.csv").string() + "'}\n"
                           "    inputs: {in: data.actuators}\n";
  const furrow::ValidatedGraph g =
      furrow::validate_graph(furrow::parse_graph_string(yaml, "csv_sink_test"), registry);
  const furrow::RunResult rr = furrow::run_graph(g, furrow::RunOptions{});
  ASSERT_TRUE(rr.status) << rr.status.message();
  auto rows = [](const fs::path& p) {
    std::vector<std::vector<std::string>> out;
    std::ifstream in(p);
    std::string line;
    std::getline(in, line);  // header
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::stringstream ss(line);
      std::string cell;
      while (std::getline(ss, cell, ',')) f.push_back(cell);
      out.push_back(f);
    }
    return out;
  };
  const auto servo = rows(root / "servo.csv");
  const auto act = rows(root / "act.csv");
  ASSERT_EQ(servo.size(), 4u);
  ASSERT_EQ(act.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    ASSERT_EQ(servo[i].size(), 4u) << "stamp, type, pan_angle, applied_pan_angle";
    EXPECT_EQ(servo[i][1], "ServoCommand");
    EXPECT_DOUBLE_EQ(std::stod(servo[i][2]), r.servos[i].pan_angle);
    EXPECT_DOUBLE_EQ(std::stod(servo[i][3]), r.servos[i].applied_pan_angle);
    ASSERT_EQ(act[i].size(), 8u) << "stamp, type, five engagements, gear";
    EXPECT_EQ(act[i][1], "ActuatorCommand");
    EXPECT_DOUBLE_EQ(std::stod(act[i][3]), r.cmds[i].right_clutch);
    EXPECT_DOUBLE_EQ(std::stod(act[i][6]), r.cmds[i].throttle);
    EXPECT_EQ(act[i][7], "3");
  }
  fs::remove_all(root);
}

TEST(IoDataset, RequireNamesMissingStream) {
  const fs::path root = temp_dir("require");
  record_dataset(root / "ds", 2);
  fs::remove(root / "ds" / "actuators.csv");
  const std::string e =
      replay_error("path: '" + (root / "ds").string() + "'\nrequire: [down, actuators]");
  EXPECT_NE(e.find("required stream 'actuators'"), std::string::npos) << e;
  const std::string e2 = replay_error("path: '" + (root / "ds").string() + "'\nrequire: [lidar]");
  EXPECT_NE(e2.find("unknown stream 'lidar'"), std::string::npos) << e2;
  const std::string e3 = replay_error("path: '" + (root / "nope").string() + "'");
  EXPECT_NE(e3.find("does not exist"), std::string::npos) << e3;
  fs::remove_all(root);
}

TEST(IoDataset, MissingImageNamesFileAndFrame) {
  const fs::path root = temp_dir("missing");
  record_dataset(root / "ds", 6);
  fs::remove(root / "ds" / "down" / "000003.png");
  // Keep the PNG count consistent with the rows by also dropping... nothing: fewer PNGs than rows
  // is allowed at open (the gap is found at the frame).
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
  EXPECT_NE(e.find("missing image"), std::string::npos) << e;
  EXPECT_NE(e.find("000003.png"), std::string::npos) << e;
  EXPECT_NE(e.find("frame 3"), std::string::npos) << e;
  fs::remove_all(root);
}

TEST(IoDataset, CorruptImageNamesFileAndFrameAndCanBeSkipped) {
  const fs::path root = temp_dir("corrupt");
  record_dataset(root / "ds", 6);
  {
    std::ofstream f(root / "ds" / "down" / "000002.png", std::ios::binary | std::ios::trunc);
    f << "\x89PNG garbage, not an image";
  }
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
  EXPECT_NE(e.find("corrupt"), std::string::npos) << e;
  EXPECT_NE(e.find("000002.png"), std::string::npos) << e;
  EXPECT_NE(e.find("frame 2"), std::string::npos) << e;

  NodeHarness<CaptureDataset> cap("path: '" + (root / "ds").string() + "'\nskip_corrupt: true");
  ASSERT_TRUE(cap.open());
  const Status st = cap.produce();
  ASSERT_TRUE(st) << st.message();
  EXPECT_EQ(cap.outputs(CaptureDataset::kDown).size(), 5u);
  EXPECT_EQ(cap.outputs(CaptureDataset::kGroundtruth).size(), 6u);
  EXPECT_EQ(cap.counters().at("skipped_frames"), 1);
  fs::remove_all(root);
}

namespace {

std::uint32_t crc32(const std::string& bytes) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : bytes) {
    c ^= b;
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return ~c;
}

std::string be32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}

std::string chunk(const std::string& type, const std::string& data) {
  return be32(static_cast<std::uint32_t>(data.size())) + type + data + be32(crc32(type + data));
}

// A small, well-formed PNG file whose IHDR claims `w` x `h` grey pixels.
std::string tiny_png_claiming(std::uint32_t w, std::uint32_t h) {
  std::string ihdr = be32(w) + be32(h) + std::string("\x08\x00\x00\x00\x00", 5);
  // A valid zlib stream (of a few zero bytes), far too short for the claimed size.
  const std::string idat("\x78\x9c\x63\x60\x00\x00\x00\x02\x00\x01", 10);
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", idat) +
         chunk("IEND", "");
}

long peak_rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return 0;
}

}  // namespace

// A PNG header claiming 65536 x 16384 pixels in a file of a hundred bytes: refused from the
// header, before anything is allocated (it used to allocate 1 GiB first).
TEST(IoDataset, HugePngHeaderIsRefusedBeforeAllocating) {
  const fs::path root = temp_dir("huge_png");
  record_dataset(root / "ds", 4);
  const long before = peak_rss_kb();
  for (const auto& [w, h, phrase] :
       {std::tuple{65536u, 16384u, "beyond the limit"}, std::tuple{16000u, 4000u, "only"}}) {
    const std::string png = tiny_png_claiming(w, h);
    EXPECT_LT(png.size(), 130u);
    std::ofstream(root / "ds" / "down" / "000001.png", std::ios::binary | std::ios::trunc) << png;
    const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
    EXPECT_NE(e.find("000001.png"), std::string::npos) << e;
    EXPECT_NE(e.find("claims " + std::to_string(w) + " x " + std::to_string(h)), std::string::npos)
        << e;
    EXPECT_NE(e.find(phrase), std::string::npos) << e;
  }
  EXPECT_LT(peak_rss_kb() - before, 200 * 1024) << "the reader allocated for the claimed size";
  fs::remove_all(root);
}

// A JPEG named .png: refused (a dataset frame must be lossless), not decoded by the fallback.
TEST(IoDataset, JpegNamedPngIsRefused) {
  const fs::path root = temp_dir("jpeg_png");
  record_dataset(root / "ds", 4);
  std::vector<std::uint8_t> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", noise_image(64, 48, CV_8UC1, 3), jpeg));
  std::ofstream(root / "ds" / "down" / "000002.png", std::ios::binary | std::ios::trunc)
      .write(reinterpret_cast<const char*>(jpeg.data()), static_cast<std::streamsize>(jpeg.size()));
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
  EXPECT_NE(e.find("000002.png"), std::string::npos) << e;
  EXPECT_NE(e.find("JPEG"), std::string::npos) << e;
  fs::remove_all(root);
}

// A ground-truth quaternion (0, 0, 0, 0) is a broken row, not a heading of 0.
TEST(IoDataset, ZeroQuaternionInGroundTruthIsAnError) {
  const fs::path root = temp_dir("zero_quat");
  record_dataset(root / "ds", 4);
  const fs::path gt = root / "ds" / "groundtruth.tum";
  std::string text = read_text(gt);
  const std::size_t third = text.find('\n', text.find('\n', text.find('\n') + 1) + 1);
  const std::size_t end = text.find('\n', third + 1);
  std::istringstream row(text.substr(third + 1, end - third - 1));
  std::string t;
  row >> t;
  text.replace(third + 1, end - third - 1, t + " 0.5 0.5 0 0 0 0 0");
  std::ofstream(gt, std::ios::trunc) << text;
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
  EXPECT_NE(e.find("groundtruth.tum:4"), std::string::npos) << e;
  EXPECT_NE(e.find("has norm 0"), std::string::npos) << e;
  fs::remove_all(root);
}

// Decoding ahead on the reader threads changes when images are read, never what is emitted: the
// same frames and stamps as decoding in place, and an error still arrives at its own frame, after
// every earlier frame.
TEST(IoDataset, PrefetchEmitsWhatDecodingInPlaceEmits) {
  const fs::path root = temp_dir("prefetch");
  record_dataset(root / "ds", 12);
  const std::string path = "path: '" + (root / "ds").string() + "'";
  NodeHarness<CaptureDataset> inplace(path + "\nprefetch: 0");
  NodeHarness<CaptureDataset> ahead(path + "\nprefetch: 8");
  ASSERT_TRUE(inplace.open());
  ASSERT_TRUE(ahead.open());
  ASSERT_TRUE(inplace.produce());
  ASSERT_TRUE(ahead.produce());
  for (const auto& port : {CaptureDataset::kDown, CaptureDataset::kFront}) {
    ASSERT_EQ(inplace.outputs(port).size(), ahead.outputs(port).size());
  }
  const auto a = inplace.outputs(CaptureDataset::kDown), b = ahead.outputs(CaptureDataset::kDown);
  ASSERT_EQ(a.size(), 12u);
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].stamp(), b[i].stamp());
    EXPECT_TRUE(bit_equal(a[i].get<msg::ImageFrame>().image, b[i].get<msg::ImageFrame>().image));
  }
  const auto sa = inplace.outputs(CaptureDataset::kStereo);
  const auto sb = ahead.outputs(CaptureDataset::kStereo);
  ASSERT_EQ(sa.size(), sb.size());
  for (std::size_t i = 0; i < sa.size(); ++i) {
    EXPECT_TRUE(bit_equal(sa[i].get<msg::ImagePair>().right.image,
                          sb[i].get<msg::ImagePair>().right.image));
  }

  fs::remove(root / "ds" / "down" / "000005.png");
  NodeHarness<CaptureDataset> broken(path + "\nprefetch: 8");
  ASSERT_TRUE(broken.open());
  const Status st = broken.produce();
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("frame 5"), std::string::npos) << st.message();
  EXPECT_EQ(broken.outputs(CaptureDataset::kDown).size(), 5u);  // frames 0-4, then the error
  fs::remove_all(root);
}

TEST(IoDataset, ShortTimestampFileFailsAtOpen) {
  const fs::path root = temp_dir("short");
  record_dataset(root / "ds", 5);
  const fs::path ts = root / "ds" / "down" / "timestamps.csv";
  std::string text = read_text(ts);
  text.erase(text.rfind('\n', text.size() - 2) + 1);  // drop the last row
  std::ofstream(ts, std::ios::trunc) << text;
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'");
  EXPECT_NE(e.find("shorter than the image list"), std::string::npos) << e;
  EXPECT_NE(e.find("timestamps.csv"), std::string::npos) << e;
  fs::remove_all(root);
}

TEST(IoDataset, NonMonotonicStampsNameFileAndLine) {
  const fs::path root = temp_dir("monotonic");
  record_dataset(root / "ds", 5);
  const fs::path ts = root / "ds" / "down" / "timestamps.csv";
  std::ofstream(ts, std::ios::trunc) << "index,stamp_ns\n0,100\n1,200\n2,150\n3,400\n4,500\n";
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'\nstreams: [down]");
  EXPECT_NE(e.find("timestamps.csv:4"), std::string::npos) << e;
  EXPECT_NE(e.find("not after"), std::string::npos) << e;

  std::ofstream(root / "ds" / "groundtruth.tum", std::ios::trunc)
      << "1.0 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n";
  const std::string e2 =
      replay_error("path: '" + (root / "ds").string() + "'\nstreams: [groundtruth]");
  EXPECT_NE(e2.find("groundtruth.tum:2"), std::string::npos) << e2;
  fs::remove_all(root);
}

// Issue 17 probe: a 10 MB line in timestamps.csv (or a 10 MB field in servo.csv / groundtruth.tum)
// was quoted whole in the error, 10 MB on stderr; the message now quotes 80 characters, says how
// long the text was, and still names the file and line.
TEST(IoDataset, HugeLineIsQuotedShortInTheError) {
  const fs::path root = temp_dir("huge_line");
  record_dataset(root / "ds", 5);
  const std::string huge(10'000'000, '9');
  std::ofstream(root / "ds" / "down" / "timestamps.csv", std::ios::trunc)
      << "index,stamp_ns\n0,100\n1," << huge << "\n2,300\n3,400\n4,500\n";
  const std::string e = replay_error("path: '" + (root / "ds").string() + "'\nstreams: [down]");
  EXPECT_NE(e.find("timestamps.csv:3"), std::string::npos) << e.substr(0, 300);
  EXPECT_NE(e.find("(10000002 characters)"), std::string::npos) << e.substr(0, 300);
  EXPECT_LT(e.size(), 400u) << e.substr(0, 300);
  std::ofstream(root / "ds" / "servo.csv", std::ios::trunc)
      << "stamp_ns,pan_angle,applied_pan_angle\n100,0.1," << huge << "x\n";
  const std::string e2 = replay_error("path: '" + (root / "ds").string() + "'\nstreams: [servo]");
  EXPECT_NE(e2.find("servo.csv:2"), std::string::npos) << e2.substr(0, 300);
  EXPECT_LT(e2.size(), 400u) << e2.substr(0, 300);
  fs::remove_all(root);
}

TEST(IoDataset, WriterLeavesNothingOnAbortAndRefusesExisting) {
  const fs::path root = temp_dir("atomic");
  {
    furrow::io::DatasetWriter w;
    ASSERT_TRUE(w.open(root / "ds", false));
    ASSERT_TRUE(w.write_image("down", 1, noise_image(32, 32, CV_8UC1, 1)));
    EXPECT_TRUE(fs::exists(root / "ds.partial"));
    EXPECT_FALSE(fs::exists(root / "ds"));
    // Destroyed without finish(): like an error midway.
  }
  EXPECT_FALSE(fs::exists(root / "ds.partial"));
  EXPECT_FALSE(fs::exists(root / "ds"));
  {
    furrow::io::DatasetWriter w;
    ASSERT_TRUE(w.open(root / "ds", false));
    ASSERT_TRUE(w.write_image("down", 1, noise_image(32, 32, CV_8UC1, 1)));
    const Status bad = w.write_image("down", 1, noise_image(32, 32, CV_8UC1, 2));
    EXPECT_FALSE(bad);
    EXPECT_NE(bad.message().find("not after"), std::string::npos);
    ASSERT_TRUE(w.finish({}));
  }
  EXPECT_TRUE(fs::exists(root / "ds" / "dataset.yaml"));
  furrow::io::DatasetWriter w2;
  const Status st = w2.open(root / "ds", false);
  EXPECT_FALSE(st);
  EXPECT_NE(st.message().find("already exists"), std::string::npos);
  fs::remove_all(root);
}

TEST(IoDataset, TumSinkWritesTumLines) {
  const fs::path root = temp_dir("tum");
  const fs::path path = root / "sub" / "trajectory.tum";
  NodeHarness<TumSink> sink("path: '" + path.string() + "'");
  ASSERT_TRUE(sink.open());
  msg::Pose2D p;
  p.x = 1.5;
  p.y = -2.0;
  p.theta = M_PI / 2;
  sink.push(TumSink::kPose, 2'000'000'001LL, p);
  ASSERT_TRUE(sink.run());
  ASSERT_TRUE(sink.close());
  std::istringstream line(read_text(path));
  std::string t;
  double x, y, z, qx, qy, qz, qw;
  line >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
  EXPECT_EQ(t, "2.000000001");
  EXPECT_EQ(x, 1.5);
  EXPECT_EQ(y, -2.0);
  EXPECT_EQ(z, 0.0);
  EXPECT_EQ(qx, 0.0);
  EXPECT_EQ(qy, 0.0);
  EXPECT_NEAR(qz, std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(qw, std::sqrt(0.5), 1e-15);
  fs::remove_all(root);
}

namespace {

long rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  }
  return 0;
}

// Minimal runtime context to drive a source without the harness (which keeps every output).
class BareContext : public furrow::Context {
 public:
  const std::string& node_id() const override { return id_; }
  const std::string& node_type() const override { return id_; }
  furrow::RunMode mode() const override { return furrow::RunMode::kReplay; }
  double realtime_factor() const override { return 0; }
  bool stop_requested() const override { return false; }
  const fs::path& graph_dir() const override { return dir_; }
  void info(const std::string&) override {}
  void warning(const std::string&) override {}
  void count(const std::string&, std::int64_t) override {}

 private:
  std::string id_ = "capture";
  fs::path dir_ = ".";
};

}  // namespace

TEST(IoDataset, ReplayMemoryStaysFlat) {
  // AddressSanitizer keeps freed blocks in quarantine (256 MB by default), so RSS grows by design.
  FURROW_SKIP_UNDER_ASAN("resident memory is not meaningful with ASan's quarantine");
  const fs::path root = temp_dir("memory");
  const int n = 150;
  {
    // 640x480 smooth frames: small PNGs on disk, 300 kB each decoded (45 MB if preloaded).
    furrow::io::DatasetWriter w;
    ASSERT_TRUE(w.open(root / "ds", false));
    cv::Mat small = noise_image(40, 30, CV_8UC1, 5), big;
    for (int i = 0; i < n; ++i) {
      cv::resize(small, big, {640, 480}, 0, 0, cv::INTER_LINEAR);
      big += cv::Scalar(i % 50);
      ASSERT_TRUE(w.write_image("down", 1000 + i * 33'000'000LL, big));
    }
    ASSERT_TRUE(w.finish({}));
  }
  CaptureDataset::Params p;
  p.path = (root / "ds").string();
  static const furrow::NodeTypeInfo type =
      furrow::make_node_type<CaptureDataset>("capture.dataset");
  CaptureDataset node(p);
  BareContext ctx;
  ASSERT_TRUE(node.open(ctx));
  std::vector<furrow::OutputSet::Emission> sink;
  long after_warmup = 0, peak = 0;
  int frames = 0;
  for (;;) {
    sink.clear();
    furrow::OutputSet out(type.contract, sink);
    const Status st = node.produce(out);
    if (st.is_end_of_stream()) break;
    ASSERT_TRUE(st) << st.message();
    frames += static_cast<int>(sink.size());
    if (frames == 10) after_warmup = rss_kb();
    if (frames > 10) peak = std::max(peak, rss_kb());
  }
  node.close(ctx);
  EXPECT_EQ(frames, n);
  // Preloading would add ~45 MB; streaming stays within a few frames.
  EXPECT_LT(peak - after_warmup, 8 * 1024)
      << "RSS grew from " << after_warmup << " kB to " << peak << " kB";
  fs::remove_all(root);
}

// restamp: monotonic (live mode): every packet carries CLOCK_MONOTONIC at its emission, in order,
// and packets recorded at one instant keep one stamp; replay ignores it (recorded stamps).
TEST(IoDataset, RestampMonotonicStampsWithTheClockInLiveModeOnly) {
  const fs::path root = temp_dir("restamp");
  const fs::path dir = root / "ds";
  const Recorded r = record_dataset(dir, 8);
  auto mono = [] {
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
  };
  furrow::NodeRegistry registry;
  registry.load_default_path();
  for (const furrow::RunMode mode : {furrow::RunMode::kLive, furrow::RunMode::kReplay}) {
    const fs::path out = root / (mode == furrow::RunMode::kLive ? "live" : "replay");
    const std::string yaml =
        "nodes:\n"
        "  - {id: data, type: capture.dataset, params: {path: '" + dir.string() +
        "', streams: [groundtruth, servo], restamp: monotonic}}\n"
        "  - {id: gt, type: util.csv_sink, params: {path: '" + (out / "gt.csv").string() +
        "'}, inputs: {in: data.groundtruth}}\n"
        "  - {id: servo, type: util.csv_sink, params: {path: '" + (out / "servo.csv").string() +
        "'}, inputs: {in: data.servo}}\n";
    const auto graph = furrow::validate_graph(furrow::parse_graph_string(yaml, "restamp"), registry);
    furrow::RunOptions o;
    o.mode = mode;
    o.realtime_factor = 0;  // as fast as possible: the stamps still come from the clock
    const std::int64_t before = mono();
    const auto result = furrow::run_graph(graph, o);
    const std::int64_t after = mono();
    ASSERT_TRUE(result.status) << result.status.message();
    auto stamps = [](const fs::path& csv) {
      std::vector<std::int64_t> v;
      std::ifstream in(csv);
      std::string line;
      std::getline(in, line);  // header
      while (std::getline(in, line)) v.push_back(std::stoll(line.substr(0, line.find(','))));
      return v;
    };
    const auto gt = stamps(out / "gt.csv");
    const auto servo = stamps(out / "servo.csv");
    ASSERT_EQ(gt.size(), r.stamps.size());
    ASSERT_EQ(servo.size(), r.stamps.size());
    for (std::size_t i = 0; i < gt.size(); ++i) {
      EXPECT_EQ(gt[i], servo[i]) << "one instant, one stamp";
      if (mode == furrow::RunMode::kReplay) {
        EXPECT_EQ(gt[i], r.stamps[i]);
      } else {
        EXPECT_GE(gt[i], before);
        EXPECT_LE(gt[i], after);
        if (i > 0) {
          EXPECT_GT(gt[i], gt[i - 1]);
        }
      }
    }
  }
  fs::remove_all(root);
}

// Replay on one thread with the dataset's reader threads decoding ahead (prefetch > 0): the
// executor's one-thread mode claims nodes with relaxed loads and stores (Runtime::solo_ in
// framework/src/executor.cpp), which is right only if every chain runs on the calling thread even
// while other threads (the decoders) exist. Run under ThreadSanitizer by `./setup.sh test tsan`
// (its filter takes IoDatasetThreads): a chain entered from a decoder thread would race on a
// node's claim flag and its stats and be reported. In every build it checks that what the
// fan-in node (io.record, four inputs) and two csv sinks wrote is the dataset, bit for bit.
TEST(IoDatasetThreads, OneThreadReplayWithPrefetchingReaderRecordsTheDatasetExactly) {
  furrow::NodeRegistry registry;
  registry.load_default_path();
  if (!registry.find("util.csv_sink") || !registry.find("io.record")) {
    GTEST_SKIP() << "util or io plugin not built";
  }
  const fs::path root = temp_dir("solo_prefetch");
  const Recorded r = record_dataset(root / "ds", 24);
  const std::string ds = (root / "ds").string();
  const std::string yaml =
      "nodes:\n"
      "  - {id: data, type: capture.dataset, params: {path: '" + ds + "', prefetch: 4, "
      "streams: [down, stereo, groundtruth, servo]}}\n"
      "  - {id: rec, type: io.record, params: {path: '" + (root / "copy").string() + "'}, "
      "inputs: {down: data.down, stereo: data.stereo, groundtruth: data.groundtruth, servo: data.servo}}\n"
      "  - {id: gt, type: util.csv_sink, params: {path: '" + (root / "gt.csv").string() +
      "'}, inputs: {in: data.groundtruth}}\n"
      "  - {id: servo, type: util.csv_sink, params: {path: '" + (root / "servo.csv").string() +
      "'}, inputs: {in: data.servo}}\n";
  const auto graph =
      furrow::validate_graph(furrow::parse_graph_string(yaml, "solo_prefetch"), registry);
  furrow::RunOptions o;
  o.mode = furrow::RunMode::kReplay;
  o.threads = 1;
  const furrow::RunResult rr = furrow::run_graph(graph, o);
  ASSERT_TRUE(rr.status) << rr.status.message();

  NodeHarness<CaptureDataset> cap("path: '" + (root / "copy").string() +
                                  "'\nrequire: [down, stereo, groundtruth, servo]");
  ASSERT_TRUE(cap.open());
  const Status st = cap.produce();
  ASSERT_TRUE(st) << st.message();
  const auto down = cap.outputs(CaptureDataset::kDown);
  const auto stereo = cap.outputs(CaptureDataset::kStereo);
  const auto gt = cap.outputs(CaptureDataset::kGroundtruth);
  ASSERT_EQ(down.size(), r.stamps.size());
  ASSERT_EQ(stereo.size(), r.stamps.size());
  ASSERT_EQ(gt.size(), r.stamps.size());
  for (std::size_t i = 0; i < r.stamps.size(); ++i) {
    EXPECT_EQ(down[i].stamp(), r.stamps[i]);
    EXPECT_TRUE(bit_equal(down[i].get<msg::ImageFrame>().image, r.down[i])) << "down " << i;
    EXPECT_TRUE(bit_equal(stereo[i].get<msg::ImagePair>().left.image, r.left[i])) << "left " << i;
    EXPECT_TRUE(bit_equal(stereo[i].get<msg::ImagePair>().right.image, r.right[i]))
        << "right " << i;
    EXPECT_EQ(gt[i].get<msg::Pose2D>().x, r.poses[i].x);
  }
  auto lines = [](const fs::path& p) {
    std::ifstream in(p);
    return static_cast<std::size_t>(std::count(std::istreambuf_iterator<char>(in),
                                               std::istreambuf_iterator<char>(), '\n'));
  };
  EXPECT_EQ(lines(root / "gt.csv"), r.stamps.size() + 1);  // header + one row per stamp
  EXPECT_EQ(lines(root / "servo.csv"), r.stamps.size() + 1);
  fs::remove_all(root);
}
