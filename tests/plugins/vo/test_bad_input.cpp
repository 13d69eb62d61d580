// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>

#include "vo/camera_fusion.hpp"
#include "vo/ground_projection.hpp"
#include "vo/icr.hpp"
#include "vo/klt_tracker.hpp"
#include "vo/odometry.hpp"
#include "vo/phase_correlation.hpp"
#include "vo/rigid_motion.hpp"
#include "vo_test_images.hpp"

namespace furrow::vo {
namespace {

cv::Mat noise_image(cv::Size s, int seed) {
  cv::Mat m(s, CV_8U);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(m, m, cv::Size(5, 5), 1.5);
  return m;
}

TEST(BadInput, PhaseCorrelatorSizeChangeResets) {
  PhaseCorrelator pc;
  const cv::Mat a = noise_image({320, 240}, 1);
  EXPECT_TRUE(pc.process(a).reset);
  EXPECT_FALSE(pc.process(a).reset);
  const PhaseShift s = pc.process(noise_image({160, 120}, 2));
  EXPECT_TRUE(s.reset);
  EXPECT_FALSE(s.valid);
  EXPECT_EQ(pc.dft_size(), cv::Size(160, 120));
  const PhaseShift t = pc.process(noise_image({160, 120}, 2));
  EXPECT_TRUE(t.valid);
  EXPECT_NEAR(t.shift.x, 0.0, 1e-6);

  PhaseCorrelatorParams strict;
  strict.reset_on_size_change = false;
  PhaseCorrelator pc2(strict);
  pc2.process(a);
  EXPECT_THROW(pc2.process(noise_image({160, 120}, 2)), std::invalid_argument);
}

TEST(BadInput, PhaseCorrelatorNonFiniteAndColour) {
  PhaseCorrelator pc;
  cv::Mat f(240, 320, CV_32F, cv::Scalar(NAN));
  pc.process(f);
  const PhaseShift s = pc.process(f);
  EXPECT_FALSE(s.valid);
  EXPECT_FALSE(std::isnan(s.shift.x) || std::isnan(s.response));
  cv::Mat colour;
  cv::cvtColor(noise_image({320, 240}, 3), colour, cv::COLOR_GRAY2BGR);
  pc.reset();
  pc.process(colour);
  EXPECT_TRUE(pc.process(colour).valid);
}

TEST(BadInput, KltEmptyUniformAndSizeChange) {
  KltTracker klt;
  const FlowField e = klt.process(cv::Mat());
  EXPECT_TRUE(e.tracks.empty());
  const cv::Mat grey(240, 320, CV_8U, cv::Scalar(90));
  EXPECT_TRUE(klt.process(grey).reset);
  const FlowField u = klt.process(grey);
  EXPECT_TRUE(u.tracks.empty());  // zero features: defined, empty output
  EXPECT_EQ(klt.live_features(), 0u);

  const cv::Mat a = noise_image({320, 240}, 4);
  klt.process(a);
  EXPECT_GT(klt.live_features(), 50u);
  const FlowField same = klt.process(a);
  EXPECT_GT(same.tracks.size(), 50u);
  const FlowField resized = klt.process(noise_image({640, 480}, 5));
  EXPECT_TRUE(resized.reset);
  EXPECT_TRUE(resized.tracks.empty());
  EXPECT_EQ(resized.image_size, cv::Size(640, 480));

  KltParams strict;
  strict.reset_on_size_change = false;
  KltTracker k2(strict);
  k2.process(a);
  EXPECT_THROW(k2.process(noise_image({640, 480}, 5)), std::invalid_argument);
  EXPECT_THROW(k2.process(cv::Mat(10, 10, CV_32F)), std::invalid_argument);
}

TEST(BadInput, EmptyFlowGivesZeroMotion) {
  const IcrEstimate icr = estimate_icr({}, {});
  EXPECT_FALSE(icr.valid);
  EXPECT_EQ(icr.dtheta, 0.0);
  const RigidMotion2D rm = fit_rigid_motion({}, {});
  EXPECT_FALSE(rm.valid);
  EXPECT_EQ(rm.angle, 0.0);
  EXPECT_EQ(rm.inlier_ratio, 0.0);
  // Zero-length flow (vehicle stopped): zero rotation, zero translation.
  std::vector<Eigen::Vector2d> pts = {{1, 2}, {3, 4}, {5, 1}};
  const IcrEstimate still = estimate_icr(pts, pts);
  EXPECT_TRUE(still.valid);
  EXPECT_EQ(still.dtheta, 0.0);
  EXPECT_EQ(still.translation.norm(), 0.0);
  // NaN correspondences are ignored.
  std::vector<Eigen::Vector2d> to = {{1, 2.5}, {NAN, 4}, {5, 1.5}};
  const IcrEstimate partial = estimate_icr(pts, to);
  EXPECT_TRUE(std::isfinite(partial.dtheta));
  EXPECT_TRUE(partial.translation.allFinite());

  const BodyMotion bm = estimate_body_motion(GroundFlow{}, RigidFitParams{});
  EXPECT_FALSE(bm.valid);
  EXPECT_EQ(bm.dx, 0.0);
  EXPECT_EQ(bm.dtheta, 0.0);
  const GroundProjector g = GroundProjector::scale(ScaleModel{});
  EXPECT_TRUE(project_flow({}, g).prev.empty());
  EXPECT_FALSE(g.pixel_to_body({NAN, 1.0}));
}

TEST(BadInput, OdometryIgnoresNonFinite) {
  OdometryIntegrator odo;
  EXPECT_FALSE(odo.integrate(OdometryIncrement{NAN, 0.0, Eigen::Matrix2d::Zero()}));
  EXPECT_FALSE(odo.integrate(OdometryIncrement{0.1, INFINITY, Eigen::Matrix2d::Zero()}));
  EXPECT_EQ(odo.pose().x, 0.0);
  EXPECT_EQ(odo.pose().theta, 0.0);
  EXPECT_TRUE(odo.covariance().allFinite());
  EXPECT_NEAR(wrap_angle(3 * M_PI), M_PI, 1e-12);
}

}  // namespace
}  // namespace furrow::vo
