// SPDX-License-Identifier: Apache-2.0
// The wire codec of io.publish / io.subscribe (plugins/io/wire.hpp): every message type of
// furrow/messages.hpp round-trips bit-exactly (images of several depths, Eigen covariances,
// stamps), and corrupted frames (every truncation, random byte flips, random garbage, lying
// length fields) are rejected or decoded without crashing. Also the NTP-style offset estimate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "furrow/messages.hpp"
#include "io/wire.hpp"

namespace furrow::io::wire {
namespace {

template <class T>
T round_trip(const T& value, Timestamp stamp = 1234567890123456789LL) {
  FrameHeader h;
  h.session = 0x1122334455667788ULL;
  h.seq = 42;
  h.send_ns = -5;
  std::string frame, error;
  EXPECT_TRUE(encode_data(Packet::make<T>(stamp, value), h, frame, error)) << error;
  FrameHeader got;
  Packet p;
  EXPECT_TRUE(decode_frame(frame.data(), frame.size(), got, p, error)) << error;
  EXPECT_EQ(got.kind, FrameKind::kData);
  EXPECT_EQ(got.session, h.session);
  EXPECT_EQ(got.seq, 42u);
  EXPECT_EQ(got.send_ns, -5);
  EXPECT_EQ(got.stamp, stamp);
  EXPECT_EQ(p.stamp(), stamp);
  EXPECT_EQ(got.type, std::string(message_type_name<T>()));
  // Decode then encode gives the same bytes: a field read into the wrong member changes them.
  std::string again;
  EXPECT_TRUE(encode_data(p, got, again, error)) << error;
  EXPECT_TRUE(frame == again) << message_type_name<T>() << ": re-encoding the decoded packet differs";
  return p.get<T>();
}

bool same_mat(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  if (a.type() != b.type() || a.size() != b.size()) return false;
  for (int y = 0; y < a.rows; ++y) {
    if (std::memcmp(a.ptr(y), b.ptr(y), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

cv::Mat random_mat(int rows, int cols, int type, std::uint32_t seed) {
  cv::Mat m(rows, cols, type);
  std::mt19937 rng(seed);
  for (std::size_t i = 0; i < m.total() * m.elemSize(); ++i) m.data[i] = static_cast<uchar>(rng());
  return m;
}

msg::ImageFrame frame(int rows, int cols, int type) {
  msg::ImageFrame f;
  f.camera = "down";
  f.index = 1234;
  f.image = random_mat(rows, cols, type, static_cast<std::uint32_t>(rows * 31 + type));
  return f;
}

TEST(Wire, EveryMessageTypeHasACodec) {
  const std::vector<std::string> expected = {
      "ActuatorCommand", "Diagnostics",  "FlowField",       "GroundDisplacement",
      "GroundFlow",      "ImageFrame",   "ImagePair",       "MotionIncrement",
      "Pose2D",          "RangeBearing", "Scalar",          "ServoCommand",
      "TagObservation",  "VehicleState"};
  EXPECT_EQ(codec_types(), expected);
  EXPECT_FALSE(has_codec("Any"));
  std::string frame, error;
  EXPECT_FALSE(encode_data(Packet::make(0, AnyMessage{}), FrameHeader{}, frame, error));
  EXPECT_NE(error.find("message type 'Any' has no wire codec"), std::string::npos) << error;
}

TEST(Wire, ImagesRoundTripBitExactForEveryDepth) {
  for (int type : {CV_8UC1, CV_8UC3, CV_16UC1, CV_32FC1, CV_64FC2, CV_8UC4}) {
    const msg::ImageFrame f = frame(48, 64, type);
    const msg::ImageFrame g = round_trip(f);
    EXPECT_EQ(g.camera, "down");
    EXPECT_EQ(g.index, 1234);
    EXPECT_TRUE(same_mat(f.image, g.image)) << "type " << type;
  }
  // A region of interest (not continuous) and an empty image.
  const cv::Mat big = random_mat(100, 120, CV_8UC3, 7);
  msg::ImageFrame roi;
  roi.image = big(cv::Rect(10, 20, 50, 30));
  ASSERT_FALSE(roi.image.isContinuous());
  EXPECT_TRUE(same_mat(roi.image, round_trip(roi).image));
  EXPECT_TRUE(round_trip(msg::ImageFrame{}).image.empty());
  msg::ImagePair pair;
  pair.left = frame(480, 640, CV_8UC3);
  pair.left.camera = "left";
  pair.right = frame(480, 640, CV_8UC3);
  pair.right.camera = "right";
  const msg::ImagePair q = round_trip(pair);
  EXPECT_EQ(q.left.camera, "left");
  EXPECT_EQ(q.right.camera, "right");
  EXPECT_TRUE(same_mat(pair.left.image, q.left.image));
  EXPECT_TRUE(same_mat(pair.right.image, q.right.image));
}

TEST(Wire, NumericMessagesRoundTripBitExact) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  msg::RangeBearing rb;
  rb.valid = true;
  rb.range = 12.345678901234567;
  rb.bearing = -0.1;
  rb.covariance << 1e-4, -3e-7, -3e-7, 2.5e-5;
  rb.station_x = 1;
  rb.station_y = -2;
  rb.station_theta = 0.3;
  rb.world_x = 5e-300;
  rb.world_y = -0.0;
  const msg::RangeBearing rb2 = round_trip(rb);
  EXPECT_EQ(rb2.valid, true);
  EXPECT_EQ(rb2.range, rb.range);
  EXPECT_EQ(rb2.bearing, rb.bearing);
  EXPECT_EQ(rb2.covariance, rb.covariance);  // exact, element by element (row-major on the wire)
  EXPECT_EQ(rb2.covariance(0, 1), -3e-7);
  EXPECT_EQ(rb2.world_x, 5e-300);
  EXPECT_TRUE(std::signbit(rb2.world_y));

  msg::Pose2D pose;
  pose.x = 1.5;
  pose.y = nan;
  pose.theta = -3.14;
  for (int i = 0; i < 9; ++i) pose.covariance(i / 3, i % 3) = 0.1 * i + 0.01;
  pose.degraded = true;
  const msg::Pose2D pose2 = round_trip(pose, -7);
  EXPECT_EQ(pose2.x, 1.5);
  EXPECT_TRUE(std::isnan(pose2.y));
  EXPECT_EQ(pose2.covariance, pose.covariance);
  EXPECT_TRUE(pose2.degraded);

  msg::MotionIncrement inc;
  inc.d_distance = 0.04;
  inc.d_theta = -0.002;
  inc.covariance << 1e-6, 2e-8, 3e-8, 4e-6;
  inc.dt = 1.0 / 30;
  inc.confidence = 0.9;
  const msg::MotionIncrement inc2 = round_trip(inc);
  EXPECT_EQ(inc2.d_distance, inc.d_distance);
  EXPECT_EQ(inc2.d_theta, inc.d_theta);
  EXPECT_EQ(inc2.covariance, inc.covariance);
  EXPECT_EQ(inc2.dt, inc.dt);
  EXPECT_EQ(inc2.confidence, inc.confidence);

  msg::FlowField ff;
  ff.camera = "down";
  ff.image_size = cv::Size(320, 240);
  ff.dt = 0.033;
  ff.confidence = 0.7;
  for (int i = 0; i < 50; ++i) {
    msg::Track t;
    t.prev = {1.5f * i, 2.25f};
    t.cur = {-1.f, 3.f * i};
    t.quality = 0.5f;
    t.id = 1000000000000LL + i;
    t.age = i;
    ff.tracks.push_back(t);
  }
  const msg::FlowField ff2 = round_trip(ff);
  ASSERT_EQ(ff2.tracks.size(), 50u);
  EXPECT_EQ(ff2.image_size, ff.image_size);
  EXPECT_EQ(ff2.tracks[49].prev, ff.tracks[49].prev);
  EXPECT_EQ(ff2.tracks[49].cur, ff.tracks[49].cur);
  EXPECT_EQ(ff2.tracks[49].id, ff.tracks[49].id);
  EXPECT_EQ(ff2.tracks[49].age, 49);
  EXPECT_EQ(ff2.confidence, 0.7);
  msg::GroundFlow gf;  // the same tracks in metres: no image size on the wire
  static_cast<msg::FlowTracks&>(gf) = ff;
  const msg::GroundFlow gf2 = round_trip(gf);
  ASSERT_EQ(gf2.tracks.size(), 50u);
  EXPECT_EQ(gf2.camera, "down");
  EXPECT_EQ(gf2.dt, 0.033);
  EXPECT_EQ(gf2.tracks[49].cur, ff.tracks[49].cur);
  EXPECT_EQ(gf2.tracks[49].id, ff.tracks[49].id);
  EXPECT_EQ(gf2.confidence, 0.7);

  msg::GroundDisplacement gd{"down", 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  const msg::GroundDisplacement gd2 = round_trip(gd);
  EXPECT_EQ(gd2.camera, "down");
  EXPECT_EQ(gd2.dy, 0.2);
  EXPECT_EQ(gd2.var_dtheta, 0.6);
  EXPECT_EQ(gd2.confidence, 0.7);

  msg::TagObservation tag;
  tag.found = true;
  tag.confidence = 0.8;
  tag.left_px = {320.25, 240.5};
  tag.right_px = {300.125, 240.5};
  tag.disparity = 20.125;
  tag.match_score = 0.95;
  tag.pan_angle = 0.7;
  const msg::TagObservation tag2 = round_trip(tag);
  EXPECT_TRUE(tag2.found);
  EXPECT_EQ(tag2.left_px, tag.left_px);
  EXPECT_EQ(tag2.right_px, tag.right_px);
  EXPECT_EQ(tag2.disparity, tag.disparity);
  EXPECT_EQ(tag2.pan_angle, tag.pan_angle);

  msg::VehicleState vs{1, 2, 3, 4, 5, 6, 7, 8, 9};
  const msg::VehicleState vs2 = round_trip(vs);
  EXPECT_EQ(vs2.x, 1);
  EXPECT_EQ(vs2.wheel_speed_right, 8);
  EXPECT_EQ(vs2.engine_speed, 9);

  const msg::ServoCommand sc2 = round_trip(msg::ServoCommand{0.25, 0.125});
  EXPECT_EQ(sc2.pan_angle, 0.25);
  EXPECT_EQ(sc2.applied_pan_angle, 0.125);

  msg::ActuatorCommand ac = msg::ActuatorCommand::safe();
  ac.throttle = 0.3;
  ac.gear = -1;
  const msg::ActuatorCommand ac2 = round_trip(ac);
  EXPECT_EQ(ac2.left_clutch, 0.0);
  EXPECT_EQ(ac2.brake, 1.0);
  EXPECT_EQ(ac2.throttle, 0.3);
  EXPECT_EQ(ac2.gear, -1);

  msg::Diagnostics d;
  d.source = "ekf";
  d.level = msg::Diagnostics::Level::kError;
  d.message = "degraded";
  d.values = {{"nis_mean", 1.5}, {"position_sigma_m", 0.02}};
  const msg::Diagnostics d2 = round_trip(d);
  EXPECT_EQ(d2.source, "ekf");
  EXPECT_EQ(d2.level, msg::Diagnostics::Level::kError);
  EXPECT_EQ(d2.message, "degraded");
  EXPECT_EQ(d2.values, d.values);

  EXPECT_EQ(round_trip(msg::Scalar{-2.5}).value, -2.5);
}

TEST(Wire, LittleEndianLayoutIsAsDocumented) {
  FrameHeader h;
  h.session = 0x0102030405060708ULL;
  h.seq = 3;
  h.send_ns = 0x1122;
  std::string frame, error;
  ASSERT_TRUE(encode_data(Packet::make(0x0A0B, msg::Scalar{1.0}), h, frame, error));
  ASSERT_EQ(frame.size(), kHeaderSize + 2 + 6 + 4 + 8);
  EXPECT_EQ(frame.substr(0, 4), "FRWF");
  EXPECT_EQ(frame[4], static_cast<char>(kWireVersion));
  EXPECT_EQ(frame[5], 1);  // data
  EXPECT_EQ(static_cast<unsigned char>(frame[8]), 0x08);   // session, low byte first
  EXPECT_EQ(static_cast<unsigned char>(frame[15]), 0x01);
  EXPECT_EQ(frame[16], 3);                                  // seq
  EXPECT_EQ(static_cast<unsigned char>(frame[32]), 0x0B);   // stamp
  EXPECT_EQ(static_cast<unsigned char>(frame[33]), 0x0A);
  EXPECT_EQ(frame[40], 6);                                  // type name length
  EXPECT_EQ(frame.substr(42, 6), "Scalar");
  EXPECT_EQ(frame[48], 8);                                  // payload length
  EXPECT_EQ(static_cast<unsigned char>(frame[52 + 7]), 0x3F);  // 1.0 = 0x3FF0000000000000
  EXPECT_EQ(static_cast<unsigned char>(frame[52 + 6]), 0xF0);
}

TEST(Wire, ControlFramesRoundTrip) {
  for (FrameKind k : {FrameKind::kHeartbeat, FrameKind::kEnd}) {
    FrameHeader h;
    h.kind = k;
    h.session = 9;
    h.seq = 77;
    h.send_ns = 123;
    const std::string frame = encode_control(h);
    FrameHeader got;
    Packet p;
    std::string error;
    ASSERT_TRUE(decode_frame(frame.data(), frame.size(), got, p, error)) << error;
    EXPECT_EQ(got.kind, k);
    EXPECT_EQ(got.seq, 77u);
    EXPECT_EQ(got.send_ns, 123);
    EXPECT_TRUE(p.empty());
  }
}

std::vector<std::string> sample_frames() {
  std::vector<std::string> frames;
  auto add = [&](const Packet& p) {
    std::string f, e;
    EXPECT_TRUE(encode_data(p, FrameHeader{}, f, e));
    frames.push_back(f);
  };
  msg::RangeBearing rb;
  rb.valid = true;
  rb.range = 3;
  add(Packet::make(5, rb));
  add(Packet::make(6, frame(8, 10, CV_8UC3)));
  msg::FlowField ff;
  ff.tracks.resize(3);
  add(Packet::make(7, ff));
  msg::Diagnostics d;
  d.values = {{"a", 1}, {"bb", 2}};
  d.message = "hello";
  add(Packet::make(8, d));
  msg::ImagePair pair;
  pair.left = frame(4, 4, CV_16UC1);
  add(Packet::make(9, pair));
  return frames;
}

TEST(Wire, EveryTruncationIsRejectedWithAReason) {
  for (const std::string& f : sample_frames()) {
    for (std::size_t n = 0; n < f.size(); ++n) {
      FrameHeader h;
      Packet p;
      std::string error;
      EXPECT_FALSE(decode_frame(f.data(), n, h, p, error)) << "length " << n << " of " << f.size();
      EXPECT_FALSE(error.empty());
      EXPECT_TRUE(p.empty());
    }
    // One byte too many is wrong too.
    const std::string longer = f + "x";
    FrameHeader h;
    Packet p;
    std::string error;
    EXPECT_FALSE(decode_frame(longer.data(), longer.size(), h, p, error));
  }
}

TEST(Wire, RandomCorruptionNeverCrashes) {
  std::mt19937 rng(2011);
  std::size_t rejected = 0, decoded = 0;
  for (const std::string& good : sample_frames()) {
    for (int i = 0; i < 3000; ++i) {
      std::string f = good;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < flips; ++k) f[rng() % f.size()] = static_cast<char>(rng());
      FrameHeader h;
      Packet p;
      std::string error;
      if (decode_frame(f.data(), f.size(), h, p, error)) {
        ++decoded;  // a flip in a number's bytes is still a valid message
        if (h.kind == FrameKind::kData) {
          EXPECT_FALSE(p.empty());
        }
      } else {
        ++rejected;
        EXPECT_FALSE(error.empty());
      }
    }
  }
  for (int i = 0; i < 3000; ++i) {  // garbage, some with a valid magic and version
    std::string f(rng() % 200, '\0');
    for (auto& c : f) c = static_cast<char>(rng());
    if (i % 2 && f.size() > 5) f.replace(0, 5, std::string("FRWF") + static_cast<char>(kWireVersion));
    FrameHeader h;
    Packet p;
    std::string error;
    if (!decode_frame(f.data(), f.size(), h, p, error)) ++rejected;
  }
  EXPECT_GT(rejected, 0u);
  EXPECT_GT(decoded, 0u);
}

TEST(Wire, LyingLengthsAndBadValuesAreRejected) {
  std::string good, error;
  msg::ImageFrame f = frame(4, 4, CV_8UC1);
  ASSERT_TRUE(encode_data(Packet::make(1, f), FrameHeader{}, good, error));
  auto rejects = [](std::string frame, std::size_t at, std::uint32_t value, const char* what) {
    for (int i = 0; i < 4; ++i) frame[at + i] = static_cast<char>((value >> (8 * i)) & 0xff);
    FrameHeader h;
    Packet p;
    std::string e;
    EXPECT_FALSE(decode_frame(frame.data(), frame.size(), h, p, e)) << what;
    return e;
  };
  const std::size_t payload = kHeaderSize + 2 + std::strlen("ImageFrame") + 4;
  // camera string length, image type, rows, cols (payload: str "down", i64 index, mat)
  EXPECT_NE(rejects(good, payload, 0xFFFFFFF0u, "string length").find("string"), std::string::npos);
  const std::size_t mat = payload + 4 + 4 + 8;
  EXPECT_NE(rejects(good, mat, 0x7FFF, "image type").find("image type"), std::string::npos);
  EXPECT_NE(rejects(good, mat + 4, 0x7FFFFFFF, "rows").find("image size"), std::string::npos);
  EXPECT_NE(rejects(good, mat + 8, 100, "cols").find("truncated"), std::string::npos);
  // The frame's payload length disagreeing with what follows.
  EXPECT_NE(rejects(good, kHeaderSize + 2 + 10, 3, "payload length").find("payload length"),
            std::string::npos);
  std::string version = good;
  version[4] = 9;
  FrameHeader h;
  Packet p;
  EXPECT_FALSE(decode_frame(version.data(), version.size(), h, p, error));
  EXPECT_NE(error.find("wire version 9"), std::string::npos) << error;
  std::string kind = good;
  kind[5] = 7;
  EXPECT_FALSE(decode_frame(kind.data(), kind.size(), h, p, error));
  std::string type = good;
  type[kHeaderSize + 2] = 'X';
  EXPECT_FALSE(decode_frame(type.data(), type.size(), h, p, error));
  EXPECT_NE(error.find("unknown message type 'XmageFrame'"), std::string::npos) << error;
  msg::RangeBearing rb;
  std::string b;
  ASSERT_TRUE(encode_data(Packet::make(1, rb), FrameHeader{}, b, error));
  b[kHeaderSize + 2 + std::strlen("RangeBearing") + 4] = 2;  // `valid` must be 0 or 1
  EXPECT_FALSE(decode_frame(b.data(), b.size(), h, p, error));
}

TEST(Wire, ClockSyncKeepsTheShortestRoundTrip) {
  // Publisher clock = ours + 5 ms. Legs of 1-20 ms, asymmetric; the 1 ms + 1 ms sample wins.
  const std::int64_t off = 5'000'000;
  ClockSync s(8);
  EXPECT_FALSE(s.valid());
  struct Leg {
    std::int64_t up, down;
  };
  std::int64_t t = 1'000'000'000;
  for (Leg l : {Leg{10'000'000, 2'000'000}, Leg{1'000'000, 1'000'000}, Leg{3'000'000, 20'000'000}}) {
    const std::int64_t t1 = t, t2 = t1 + l.up + off, t3 = t2 + 100'000, t4 = t3 - off + l.down;
    s.add(t1, t2, t3, t4);
    t += 100'000'000;
  }
  ASSERT_TRUE(s.valid());
  EXPECT_EQ(s.offset_ns(), off);
  EXPECT_EQ(s.delay_ns(), 2'000'000);
  // An asymmetric sample's error is at most half its round trip.
  ClockSync a;
  a.add(0, 10'000'000 + off, 10'000'000 + off, 12'000'000);
  EXPECT_LE(std::abs(a.offset_ns() - off), a.delay_ns() / 2);
  std::int64_t t1 = 0, t2 = 0, t3 = 0;
  const std::string rep = encode_sync_reply(1, 2, 3);
  ASSERT_TRUE(decode_sync_reply(rep.data(), rep.size(), t1, t2, t3));
  EXPECT_EQ(t1 + t2 + t3, 6);
  EXPECT_FALSE(decode_sync_reply(rep.data(), rep.size() - 1, t1, t2, t3));
  const std::string req = encode_sync_request(77);
  ASSERT_TRUE(decode_sync_request(req.data(), req.size(), t1));
  EXPECT_EQ(t1, 77);
  EXPECT_FALSE(decode_sync_request(rep.data(), rep.size(), t1));
}

// Every stamp of a reply but t4 is the peer's word: stamps whose differences leave int64 (found by
// fuzz_wire) are no sample. Here t3 - t2 wraps to -101 in two's complement, which used to give a
// "valid" sample with a round trip of 201 ns and a made-up offset.
TEST(Wire, ClockSyncIgnoresStampsWhoseDifferencesOverflow) {
  constexpr std::int64_t kMin = std::numeric_limits<std::int64_t>::min();
  constexpr std::int64_t kMax = std::numeric_limits<std::int64_t>::max();
  ClockSync s;
  s.add(0, kMin + 50, kMax - 50, 100);
  s.add(kMin + 1'500'000, 1'000'000, 1'000'100, 3'185'092'868'158);
  s.add(kMax, kMin, kMin, 0);
  EXPECT_FALSE(s.valid());
  EXPECT_EQ(s.samples(), 0u);
  s.add(1000, 2000, 2100, 3100);  // a sane reply still counts
  EXPECT_TRUE(s.valid());
  EXPECT_EQ(s.delay_ns(), 2000);
}

// A known offset between the two clocks (either sign; two machines' CLOCK_MONOTONIC are days
// apart), request legs 0.1-30 ms and reply legs 0.05-5 ms drawn independently (asymmetric,
// jittered), a jittered turnaround at the publisher. After every reply the estimate is the sample
// with the shortest round trip of the last `window`: its delay is up + down exactly and its
// offset error (up - down) / 2 (halved in integers: within 1 ns), so at most delay / 2. The best
// sample leaving the window is covered too (200 replies through a window of 8).
TEST(Wire, ClockSyncRecoversAKnownOffsetFromJitteredAsymmetricLegs) {
  constexpr std::size_t kWindow = 8;
  const std::int64_t offsets[] = {3 * 86'400'000'000'000LL, -1'234'567'891LL, 0};
  for (const std::int64_t off : offsets) {
    SCOPED_TRACE(off);
    ClockSync s(kWindow);
    std::mt19937_64 rng(0x5eed + static_cast<std::uint64_t>(off));
    const auto uniform = [&](std::int64_t lo, std::int64_t hi) {
      return lo + static_cast<std::int64_t>(rng() % static_cast<std::uint64_t>(hi - lo + 1));
    };
    struct Leg {
      std::int64_t up, down;
    };
    std::vector<Leg> window;  // the true legs of the samples ClockSync holds, oldest first
    std::int64_t t1 = 5'000'000'000;  // subscriber clock
    for (int i = 0; i < 200; ++i) {
      const Leg l{uniform(100'000, 30'000'000), uniform(50'000, 5'000'000)};
      const std::int64_t t2 = t1 + l.up + off;           // publisher clock
      const std::int64_t t3 = t2 + uniform(0, 200'000);  // turnaround
      const std::int64_t t4 = t3 - off + l.down;         // subscriber clock
      s.add(t1, t2, t3, t4);
      window.push_back(l);
      if (window.size() > kWindow) window.erase(window.begin());
      const Leg best = *std::min_element(window.begin(), window.end(), [](Leg a, Leg b) {
        return a.up + a.down < b.up + b.down;
      });
      const std::int64_t d = best.up + best.down;
      ASSERT_EQ(s.delay_ns(), d) << "reply " << i;
      const std::int64_t err = s.offset_ns() - off;
      EXPECT_NEAR(static_cast<double>(err), 0.5 * static_cast<double>(best.up - best.down), 1.0)
          << "reply " << i;
      EXPECT_LE(std::abs(err), d / 2 + 1) << "reply " << i;
      t1 += 100'000'000;
    }
    EXPECT_EQ(s.samples(), 200u);
    // A reply that came back before it left (a clock jumped) is ignored.
    const std::int64_t before = s.offset_ns(), delay = s.delay_ns();
    s.add(t1, t1 + off, t1 + off, t1 - 1);
    EXPECT_EQ(s.samples(), 200u);
    EXPECT_EQ(s.offset_ns(), before);
    EXPECT_EQ(s.delay_ns(), delay);
  }
}

}  // namespace
}  // namespace furrow::io::wire

namespace furrow::io::wire {
namespace {

// ZMQ_MAXMSGSIZE of io.subscribe comes from here: every frame a type can have within the limits
// fits its bound, fixed-size types have exactly one size, an image frame is the largest, and the
// decoder refuses what exceeds the limits the bound was computed from.
TEST(Wire, MaxFrameSizeBoundsEveryFrameOfItsType) {
  std::string f, error;
  msg::RangeBearing rb;
  ASSERT_TRUE(encode_data(Packet::make(1, rb), FrameHeader{}, f, error));
  EXPECT_EQ(max_frame_size("RangeBearing"), f.size());
  EXPECT_EQ(f.size(), 147u);
  msg::Pose2D pose;
  ASSERT_TRUE(encode_data(Packet::make(1, pose), FrameHeader{}, f, error));
  EXPECT_EQ(max_frame_size("Pose2D"), f.size());
  EXPECT_EQ(max_frame_size("NoSuchType"), 0u);
  WireLimits l;
  l.max_string = 16;
  l.max_image_bytes = 640 * 480 * 3;
  msg::ImageFrame img;
  img.camera = "left";
  img.image = cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3));
  ASSERT_TRUE(encode_data(Packet::make(1, img), FrameHeader{}, f, error));
  EXPECT_LE(f.size(), max_frame_size("ImageFrame", l));
  EXPECT_EQ(max_frame_size("ImageFrame", l),
            kHeaderSize + 2 + 10 + 4 + (4 + 16) + 8 + 12 + 640u * 480u * 3u);
  FrameHeader h;
  Packet p;
  EXPECT_TRUE(decode_frame(f.data(), f.size(), h, p, error, l)) << error;
  l.max_image_bytes = 640 * 480 * 3 - 1;
  EXPECT_FALSE(decode_frame(f.data(), f.size(), h, p, error, l));
  EXPECT_NE(error.find("image size"), std::string::npos) << error;
  // The image types are the largest of all with the default limits.
  std::uint64_t largest = 0;
  std::string which;
  for (const auto& t : codec_types()) {
    if (max_frame_size(t) > largest) {
      largest = max_frame_size(t);
      which = t;
    }
  }
  EXPECT_EQ(which, "ImagePair");
  EXPECT_EQ(max_frame_size_any(), largest);
  std::printf("max frame size with the default limits: RangeBearing %llu, ImageFrame %llu, "
              "ImagePair %llu, FlowField %llu, Diagnostics %llu bytes\n",
              static_cast<unsigned long long>(max_frame_size("RangeBearing")),
              static_cast<unsigned long long>(max_frame_size("ImageFrame")),
              static_cast<unsigned long long>(max_frame_size("ImagePair")),
              static_cast<unsigned long long>(max_frame_size("FlowField")),
              static_cast<unsigned long long>(max_frame_size("Diagnostics")));
  EXPECT_GT(max_frame_size("ImageFrame"), max_frame_size("Diagnostics"));
  EXPECT_GT(max_frame_size("ImageFrame"), max_frame_size("FlowField"));
  // Control and clock-sync frames.
  FrameHeader hb;
  hb.kind = FrameKind::kHeartbeat;
  EXPECT_EQ(encode_control(hb).size(), kControlFrameSize);
  EXPECT_EQ(encode_sync_request(1).size(), kSyncRequestSize);
  EXPECT_EQ(encode_sync_reply(1, 2, 3).size(), kSyncReplySize);
}

}  // namespace
}  // namespace furrow::io::wire
