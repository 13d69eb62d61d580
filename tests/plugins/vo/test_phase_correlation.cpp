// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>
#include <vector>
#include <opencv2/imgproc.hpp>

#include "vo/phase_correlation.hpp"
#include "vo_test_images.hpp"

namespace furrow::vo {
namespace {

using test::load_texture;
using test::shifted_crop;

TEST(PhaseCorrelation, RecoversThesisShiftUnderNoise) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  for (const char* name : {"gravel.png", "grass.png", "brick.png"}) {
    const cv::Mat tex = load_texture(name);
    ASSERT_FALSE(tex.empty()) << name;
    const cv::Rect crop(120, 140, 320, 240);
    // Fig. 4.1: the second image is the first translated by (30, 33) px, independent noise on both.
    const cv::Mat a = test::with_noise(tex(crop), 10.0, 1);
    const cv::Mat b = test::with_noise(shifted_crop(tex, 30.0, 33.0, crop), 10.0, 2);
    PhaseCorrelator pc;
    EXPECT_TRUE(pc.process(a).reset);
    const PhaseShift s = pc.process(b);
    EXPECT_TRUE(s.valid) << name;
    EXPECT_NEAR(s.shift.x, 30.0, 0.1) << name;
    EXPECT_NEAR(s.shift.y, 33.0, 0.1) << name;
    EXPECT_GT(s.response, 0.05) << name;
    EXPECT_LE(s.response, 1.01) << name;
  }
}

TEST(PhaseCorrelation, MatchesOpenCvOnSubPixelShifts) {
  FURROW_REQUIRE_SHARED_DATA("textures/grass.png");
  const cv::Mat tex = load_texture("grass.png");
  ASSERT_FALSE(tex.empty());
  const cv::Rect crop(96, 136, 320, 240);
  const cv::Mat a = tex(crop).clone();
  cv::Mat a32, hann;
  a.convertTo(a32, CV_32F);
  cv::createHanningWindow(hann, a.size(), CV_32F);
  PhaseCorrelator pc;
  PhaseCorrelatorParams sinc_params;
  sinc_params.subpixel = SubPixelMethod::kSinc;
  const double shifts[][2] = {{0.3, -0.2}, {2.5, 1.25}, {-4.7, 3.3}, {7.1, -6.6}, {-0.5, 0.5}};
  double worst = 0.0, worst_sinc = 0.0, worst_centroid = 0.0;
  for (const auto& sh : shifts) {
    const cv::Mat b = shifted_crop(tex, sh[0], sh[1], crop);
    cv::Mat b32;
    b.convertTo(b32, CV_32F);
    double cv_response = 0.0;
    // cv::phaseCorrelate windows its inputs in place when no padding is needed: pass copies.
    const cv::Point2d ref = cv::phaseCorrelate(a32.clone(), b32, hann, &cv_response);
    pc.reset();
    pc.process(a);
    const PhaseShift s = pc.process(b);
    ASSERT_TRUE(s.valid);
    EXPECT_NEAR(s.shift.x, ref.x, 0.05);
    EXPECT_NEAR(s.shift.y, ref.y, 0.05);
    EXPECT_NEAR(s.response, cv_response, 0.01);
    // The sinc-peak estimator removes most of the centroid's pull towards integer shifts.
    const PhaseShift sinc = phase_correlate(a, b, sinc_params);
    EXPECT_NEAR(sinc.shift.x, sh[0], 0.1);
    EXPECT_NEAR(sinc.shift.y, sh[1], 0.1);
    worst_sinc =
        std::max({worst_sinc, std::fabs(sinc.shift.x - sh[0]), std::fabs(sinc.shift.y - sh[1])});
    worst_centroid =
        std::max({worst_centroid, std::fabs(s.shift.x - sh[0]), std::fabs(s.shift.y - sh[1])});
    worst = std::max({worst, std::fabs(s.shift.x - ref.x), std::fabs(s.shift.y - ref.y)});
  }
  RecordProperty("max_abs_diff_vs_opencv_px", std::to_string(worst));
  std::cout << "max |ours - cv::phaseCorrelate| " << worst << " px; max error vs truth: centroid "
            << worst_centroid << " px, sinc " << worst_sinc << " px\n";
}

TEST(PhaseCorrelation, StreamReusesPreviousSpectrum) {
  FURROW_REQUIRE_SHARED_DATA("textures/brick.png");
  const cv::Mat tex = load_texture("brick.png");
  const cv::Rect crop(100, 100, 320, 240);
  PhaseCorrelatorParams params;
  params.subpixel = SubPixelMethod::kSinc;
  PhaseCorrelator pc(params);
  pc.process(shifted_crop(tex, 0.0, 0.0, crop));
  // Frame k is the texture moved by k * (1.5, -0.75): every pair differs by the same shift.
  for (int k = 1; k <= 5; ++k) {
    const PhaseShift s = pc.process(shifted_crop(tex, 1.5 * k, -0.75 * k, crop));
    ASSERT_TRUE(s.valid) << k;
    EXPECT_FALSE(s.reset);
    EXPECT_NEAR(s.shift.x, 1.5, 0.15) << k;
    EXPECT_NEAR(s.shift.y, -0.75, 0.15) << k;
  }
}

TEST(PhaseCorrelation, UniformAndEmptyFramesGiveZeroConfidence) {
  PhaseCorrelator pc;
  const PhaseShift e = pc.process(cv::Mat());
  EXPECT_FALSE(e.valid);
  EXPECT_EQ(e.response, 0.0);
  const cv::Mat grey(240, 320, CV_8U, cv::Scalar(128));
  pc.process(grey);
  const PhaseShift u = pc.process(grey);
  EXPECT_FALSE(u.valid);
  EXPECT_EQ(u.response, 0.0);
  EXPECT_EQ(u.shift.x, 0.0);
  EXPECT_EQ(u.shift.y, 0.0);
  const cv::Mat black = cv::Mat::zeros(240, 320, CV_8U);
  pc.process(black);
  const PhaseShift z = pc.process(black);
  EXPECT_FALSE(z.valid);
  EXPECT_FALSE(std::isnan(z.shift.x) || std::isnan(z.shift.y) || std::isnan(z.response));
}

TEST(PhaseCorrelation, RejectsUnrelatedFrames) {
  cv::Mat a(240, 320, CV_8U), b(240, 320, CV_8U);
  cv::RNG rng(7);
  rng.fill(a, cv::RNG::UNIFORM, 0, 256);
  rng.fill(b, cv::RNG::UNIFORM, 0, 256);
  const PhaseShift s = phase_correlate(a, b);
  EXPECT_LT(s.response, 0.03);
  EXPECT_FALSE(s.valid);
}

// Tiles give the local motion of a rotating frame (issue 15 item 7): the frame turned by 3 deg
// (a fast pivot turn at 30 fps) about its centre and moved by (3, -2) px, so corner tiles have to
// find about 6 px of residual beyond the full-frame shift. Each tile's shift must be the true
// content motion at its centre, and the rotation a least-squares fit of the tile vectors reads
// must be the 3 deg within 5 %. Measured: read 1.1 % (gravel), 1.8 % (grass), 3.2 % (brick) short,
// tiles within 0.58-0.83 px: the tiles still under-read a turn (issue 15 item 7, not yet fixed;
// a second correlation at each tile's own rounded shift did not help, since the corner tiles sit
// at the frame edge where the re-displaced crop does not fit).
TEST(TiledPhaseRegistration, TileShiftsFollowARotation) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  const double angle = 3.0 * M_PI / 180.0;
  const cv::Point2d step(3.0, -2.0);
  for (const char* name : {"gravel.png", "grass.png", "brick.png"}) {
    const cv::Mat tex = load_texture(name);
    ASSERT_FALSE(tex.empty()) << name;
    const cv::Rect crop(96, 136, 320, 240);
    const cv::Point2d c(crop.x + 159.5, crop.y + 119.5);  // texture pixels
    const cv::Mat a = tex(crop).clone();
    const cv::Mat b = shifted_crop(
        test::rotated_crop(tex, angle, c, cv::Rect(0, 0, tex.cols, tex.rows)), step.x, step.y, crop);
    TiledPhaseRegistration reg;
    reg.process(a);
    const TiledShift s = reg.process(b);
    ASSERT_EQ(s.tiles.size(), 9u);
    EXPECT_EQ(s.valid_tiles, 9) << name;
    double worst = 0;
    std::vector<cv::Point2d> from, to;
    for (const TileShift& t : s.tiles) {
      if (!t.valid) continue;
      // The content now at the tile's centre q came from R^-1 (q - step - c) + c.
      const cv::Point2d q(t.centre.x + crop.x, t.centre.y + crop.y);
      const cv::Point2d r = q - step - c;
      const cv::Point2d origin(std::cos(angle) * r.x + std::sin(angle) * r.y + c.x,
                               -std::sin(angle) * r.x + std::cos(angle) * r.y + c.y);
      const cv::Point2d truth = q - origin;
      worst = std::max(worst, std::hypot(t.shift.x - truth.x, t.shift.y - truth.y));
      from.push_back(q - t.shift);
      to.push_back(q);
    }
    ASSERT_GE(from.size(), 3u) << name;
    // Least-squares rotation between the centred point sets (2-D Procrustes).
    cv::Point2d mf(0, 0), mt(0, 0);
    for (std::size_t k = 0; k < from.size(); ++k) {
      mf += from[k];
      mt += to[k];
    }
    mf *= 1.0 / from.size();
    mt *= 1.0 / to.size();
    double sc = 0, ss = 0;
    for (std::size_t k = 0; k < from.size(); ++k) {
      const cv::Point2d u = from[k] - mf, v = to[k] - mt;
      sc += u.x * v.x + u.y * v.y;
      ss += u.x * v.y - u.y * v.x;
    }
    const double read = std::atan2(ss, sc);
    std::cout << "[ figures  ] " << name << " 3 deg turn: worst tile error " << worst
              << " px, rotation read " << read * 180.0 / M_PI << " deg ("
              << 100.0 * (read - angle) / angle << " %)\n";
    EXPECT_LT(worst, 1.0) << name;
    EXPECT_NEAR(read, angle, 0.05 * angle) << name;
  }
}

TEST(Heading, ArcModelRoundTrip) {
  const double offset = 0.75;
  for (double ds : {0.0, 0.01, 0.05, -0.02}) {
    for (double dt : {0.0, 1e-6, 0.003, -0.02, 0.2}) {
      // Forward model: camera point displacement for an arc of the axle centre.
      const double s = dt == 0.0 ? 1.0 : std::sin(dt) / dt;
      const double c = dt == 0.0 ? 0.0 : (1.0 - std::cos(dt)) / dt;
      const double dx = ds * s + offset * (std::cos(dt) - 1.0);
      const double dy = ds * c + offset * std::sin(dt);
      const ArcIncrement inc = heading_from_camera_displacement(dx, dy, offset);
      EXPECT_NEAR(inc.ds, ds, 1e-9) << ds << " " << dt;
      EXPECT_NEAR(inc.dtheta, dt, 1e-9) << ds << " " << dt;
    }
  }
  const ArcIncrement bad = heading_from_camera_displacement(NAN, 0.0, offset);
  EXPECT_EQ(bad.ds, 0.0);
  EXPECT_EQ(bad.dtheta, 0.0);
}

TEST(Heading, DrivingIntentionFilterDropsImprobableRotations) {
  IntentionFilterParams p;
  EXPECT_EQ(filter_heading(0.001, DrivingIntention::kStraight, p).dtheta, 0.001);
  const FilteredHeading pitch = filter_heading(0.03, DrivingIntention::kStraight, p);
  EXPECT_TRUE(pitch.rejected);
  EXPECT_EQ(pitch.dtheta, 0.0);
  EXPECT_EQ(filter_heading(0.03, DrivingIntention::kTurnLeft, p).dtheta, 0.03);
  EXPECT_TRUE(filter_heading(-0.03, DrivingIntention::kTurnLeft, p).rejected);
  EXPECT_EQ(filter_heading(-0.03, DrivingIntention::kTurnRight, p).dtheta, -0.03);
  EXPECT_TRUE(filter_heading(0.03, DrivingIntention::kTurnRight, p).rejected);
  EXPECT_TRUE(filter_heading(0.2, DrivingIntention::kUnknown, p).rejected);
  EXPECT_TRUE(filter_heading(0.001, DrivingIntention::kStopped, p).rejected);
  EXPECT_TRUE(filter_heading(NAN, DrivingIntention::kUnknown, p).rejected);
}

}  // namespace
}  // namespace furrow::vo
