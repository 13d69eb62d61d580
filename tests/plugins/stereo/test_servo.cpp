// SPDX-License-Identifier: Apache-2.0
// Pan servo: Maestro compact-protocol frames (byte exact), the pulse mapping, the tracking law,
// the servo model, and the serial link failing or missing without stopping anything.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

#include <fcntl.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <unistd.h>

#include "furrow/testing.hpp"
#include "stereo/servo.hpp"
#include "stereo/servo_tracker_node.hpp"

namespace furrow::stereo {
namespace {

using Bytes = std::vector<std::uint8_t>;

TEST(Maestro, SetTargetFramesAreByteExact) {
  // Pololu Maestro manual, "Set Target" compact protocol: 1500 us on channel 0 = 6000 quarter-us
  // = 0x84 0x00 0x70 0x2E.
  EXPECT_EQ(maestro_set_target(0, 1500.0), (Bytes{0x84, 0x00, 0x70, 0x2E}));
  EXPECT_EQ(maestro_set_target(5, 992.0), (Bytes{0x84, 0x05, 0x00, 0x1F}));   // 3968
  EXPECT_EQ(maestro_set_target(23, 2000.0), (Bytes{0x84, 0x17, 0x40, 0x3E}));  // 8000
  EXPECT_EQ(maestro_set_target(1, 1500.1), (Bytes{0x84, 0x01, 0x70, 0x2E}));  // 6000.4 rounds
  EXPECT_EQ(maestro_set_target(1, 1500.2), (Bytes{0x84, 0x01, 0x71, 0x2E}));  // 6000.8 rounds up
  // Never a data byte with the high bit set, whatever the input.
  for (double us : {-100.0, 0.0, 5000.0, std::nan(""), double(INFINITY)}) {
    const Bytes b = maestro_set_target(3, us);
    ASSERT_EQ(b.size(), 4u);
    EXPECT_EQ(b[0], 0x84);
    for (int i = 1; i < 4; ++i) EXPECT_LT(b[i], 0x80);
  }
}

TEST(Maestro, PulseMappingClampsAndInverts) {
  PulseMapping m;  // 1500 us at pan -pi/4, 500 us/rad
  EXPECT_DOUBLE_EQ(m.pulse_us(-M_PI / 4), 1500.0);
  EXPECT_NEAR(m.pulse_us(-M_PI / 4 + 0.5), 1750.0, 1e-9);
  EXPECT_DOUBLE_EQ(m.pulse_us(-3.0), 992.0);
  EXPECT_DOUBLE_EQ(m.pulse_us(3.0), 2000.0);
  EXPECT_NEAR(m.angle_rad(m.pulse_us(-0.4)), -0.4, 1e-12);
  // The field (pan -pi/2 .. 0) is inside the default pulse range.
  EXPECT_GT(m.pulse_us(-M_PI / 2), 992.0);
  EXPECT_LT(m.pulse_us(0.0), 2000.0);
}

TEST(PanTracker, SignDeadbandRateLimitAndSweep) {
  TrackerParams p;
  p.home_pan_rad = -0.8;
  PanTracker t(p);
  // Tag right of centre -> turn clockwise (pan decreases), at most max_rate * dt.
  const double c1 = t.step(p.cx_px + 200, 0.2, -0.8);
  EXPECT_LT(c1, -0.8);
  EXPECT_NEAR(c1, -0.8 - p.max_rate_rad_s * 0.2, 1e-12);
  // Inside the deadband: no change.
  const double c2 = t.step(p.cx_px + 5, 0.2, c1);
  EXPECT_DOUBLE_EQ(c2, c1);
  // Small error: gain * error, below the rate limit.
  const double c3 = t.step(p.cx_px - 40, 0.2, c2);
  EXPECT_NEAR(c3, c2 + p.gain * std::atan2(40, p.focal_px), 1e-12);
  // Lost: holds for lost_frames, then sweeps within the limits.
  for (int i = 0; i < p.lost_frames; ++i) EXPECT_DOUBLE_EQ(t.step(std::nullopt, 0.2, c3), c3);
  EXPECT_FALSE(t.sweeping());
  double lo = 1e9, hi = -1e9;
  for (int i = 0; i < 100; ++i) {
    const double c = t.step(std::nullopt, 0.2, 0.0);
    lo = std::min(lo, c);
    hi = std::max(hi, c);
    EXPECT_TRUE(t.sweeping());
  }
  EXPECT_DOUBLE_EQ(lo, p.min_pan_rad);
  EXPECT_DOUBLE_EQ(hi, p.max_pan_rad);
  // Seen again: tracking resumes at once.
  t.step(p.cx_px, 0.2, t.command());
  EXPECT_FALSE(t.sweeping());
}

TEST(ServoModel, FirstOrderLagWithRateLimit) {
  ServoModel s(ServoModelParams{0.1, 1.0}, 0.0);
  // Rate-limited: 1 rad/s for 0.2 s.
  EXPECT_NEAR(s.step(1.0, 0.2), 0.2, 1e-12);
  ServoModel lag(ServoModelParams{0.1, 100.0}, 0.0);
  EXPECT_NEAR(lag.step(1.0, 0.1), 1.0 - std::exp(-1.0), 1e-12);
  EXPECT_DOUBLE_EQ(lag.step(std::nan(""), 0.1), lag.angle());
}

msg::TagObservation tag_at(double u) {
  msg::TagObservation t;
  t.found = true;
  t.confidence = 1.0;
  t.right_px = {u, 240};
  return t;
}

std::string tmp(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("furrow_stereo_" + name)).string();
}

TEST(ServoTrackerNode, DryRunFileHoldsTheExactFrames) {
  const std::string path = tmp("servo_dry.bin");
  furrow::testing::NodeHarness<ServoTrackerNode> h("dry_run: " + path + "\nchannel: 2\nhome_pan: 0.0");
  ASSERT_TRUE(h.open());
  for (int i = 0; i < 5; ++i) h.push(ServoTrackerNode::kTag, Packet::make(i * 200'000'000LL, tag_at(500)));
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.close());
  const auto cmds = h.values(ServoTrackerNode::kServo);
  ASSERT_EQ(cmds.size(), 5u);
  std::ifstream in(path, std::ios::binary);
  const Bytes bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_EQ(bytes.size(), 20u);
  const PulseMapping m;
  for (std::size_t i = 0; i < cmds.size(); ++i) {
    const Bytes expect = maestro_set_target(2, m.pulse_us(cmds[i].pan_angle));
    EXPECT_TRUE(std::equal(expect.begin(), expect.end(), bytes.begin() + 4 * i)) << i;
  }
  EXPECT_TRUE(h.warnings().empty());
  EXPECT_LT(cmds.back().pan_angle, 0.0);  // tag on the right: turning clockwise
  EXPECT_TRUE(h.outputs(ServoTrackerNode::kStatus).empty());  // link fine: nothing to report
}

TEST(ServoTrackerNode, WritesRawFramesToARealTerminal) {
  const int master = posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(grantpt(master), 0);
  ASSERT_EQ(unlockpt(master), 0);
  const std::string slave = ptsname(master);
  {
    furrow::testing::NodeHarness<ServoTrackerNode> h("device: " + slave + "\nbaud: 115200\nhome_pan: -0.785398163397448");
    ASSERT_TRUE(h.open());
    h.push(ServoTrackerNode::kTag, Packet::make(0, tag_at(319.5)));
    ASSERT_TRUE(h.run());
    EXPECT_TRUE(h.warnings().empty());
    ASSERT_TRUE(h.close());
  }
  Bytes got(16);
  const ssize_t n = ::read(master, got.data(), got.size());
  ::close(master);
  ASSERT_EQ(n, 4);
  got.resize(4);
  EXPECT_EQ(got, (Bytes{0x84, 0x00, 0x70, 0x2E}));  // pan -pi/4 = 1500 us, raw (no tty translation)
}

TEST(ServoTrackerNode, MissingPortWarnsCountsFlagsAndContinues) {
  furrow::testing::NodeHarness<ServoTrackerNode> h(
      "device: /dev/furrow_no_such_port\nhome_pan: -0.5\nreopen_frames: 3");
  ASSERT_TRUE(h.open());  // not an error: the graph keeps running
  for (int i = 0; i < 10; ++i) h.push(ServoTrackerNode::kTag, Packet::make(i * 200'000'000LL, tag_at(600)));
  ASSERT_TRUE(h.run());
  ASSERT_FALSE(h.warnings().empty());
  EXPECT_NE(h.warnings()[0].find("/dev/furrow_no_such_port"), std::string::npos);
  EXPECT_GE(h.counters().at("serial_errors"), 3);  // the open and the retries
  EXPECT_EQ(h.warnings().size(), 1u);              // not one line per frame
  const auto cmds = h.values(ServoTrackerNode::kServo);
  ASSERT_EQ(cmds.size(), 10u);
  for (const auto& c : cmds) EXPECT_DOUBLE_EQ(c.applied_pan_angle, -0.5);  // never moved
  const auto status = h.values(ServoTrackerNode::kStatus);
  ASSERT_EQ(status.size(), 10u);
  EXPECT_EQ(status[0].level, msg::Diagnostics::Level::kWarn);
  EXPECT_EQ(status[0].values.at("link_ok"), 0.0);
}

TEST(ServoTrackerNode, NotATerminalIsAWarningNotAnError) {
  furrow::testing::NodeHarness<ServoTrackerNode> h("device: /dev/null");
  ASSERT_TRUE(h.open());
  h.push(ServoTrackerNode::kTag, Packet::make(0, tag_at(320)));
  ASSERT_TRUE(h.run());
  ASSERT_EQ(h.warnings().size(), 1u);
  EXPECT_NE(h.warnings()[0].find("/dev/null"), std::string::npos);
  EXPECT_EQ(h.values(ServoTrackerNode::kServo).size(), 1u);
}

TEST(ServoTrackerNode, BadBaudIsAParameterError) {
  furrow::testing::NodeHarness<ServoTrackerNode> h("baud: 12345");
  const Status s = h.open();
  EXPECT_TRUE(s.is_error());
  EXPECT_NE(s.message().find("baud"), std::string::npos);
}

}  // namespace
}  // namespace furrow::stereo
