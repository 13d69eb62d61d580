// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "vo/icr.hpp"
#include "vo/klt_tracker.hpp"
#include "vo/rigid_motion.hpp"
#include "vo_test_images.hpp"

namespace furrow::vo {
namespace {

struct Correspondences {
  std::vector<Eigen::Vector2d> from, to;
};

Correspondences track(const cv::Mat& a, const cv::Mat& b) {
  KltParams p;
  p.max_features = 300;
  KltTracker tracker(p);
  tracker.process(a);
  Correspondences c;
  for (const Track& t : tracker.process(b).tracks) {
    c.from.emplace_back(t.prev_pt.x, t.prev_pt.y);
    c.to.emplace_back(t.cur_pt.x, t.cur_pt.y);
  }
  return c;
}

TEST(IcrRigid, RecoverKnownRotationOfRealTexture) {
  FURROW_REQUIRE_SHARED_DATA("textures/grass.png");
  for (const char* name : {"grass.png", "gravel.png"}) {
    const cv::Mat tex = test::load_texture(name);
    ASSERT_FALSE(tex.empty());
    const cv::Rect crop(96, 136, 320, 240);
    const double angle = 0.05;  // rad, ~2.9 degrees per frame
    for (const cv::Point2d centre_tex : {cv::Point2d(260, 250), cv::Point2d(150, 420)}) {
      const cv::Mat a = tex(crop).clone();
      const cv::Mat b = test::rotated_crop(tex, angle, centre_tex, crop);
      const Correspondences c = track(a, b);
      ASSERT_GT(c.from.size(), 80u);
      const Eigen::Vector2d centre(centre_tex.x - crop.x, centre_tex.y - crop.y);

      RigidFitParams rp;
      rp.inlier_threshold = 0.5;
      const RigidMotion2D rm = fit_rigid_motion(c.from, c.to, rp);
      ASSERT_TRUE(rm.valid);
      EXPECT_NEAR(rm.angle, angle, 0.01 * angle) << name;
      ASSERT_TRUE(rm.centre_valid);
      EXPECT_LT((rm.centre - centre).norm(), 2.0) << name << " " << rm.centre.transpose();
      EXPECT_GT(rm.inlier_ratio, 0.8);

      const IcrEstimate icr = estimate_icr(c.from, c.to);
      ASSERT_TRUE(icr.valid);
      EXPECT_NEAR(icr.dtheta, angle, 0.01 * angle) << name;
      ASSERT_TRUE(icr.centre_valid);
      EXPECT_LT((icr.centre - centre).norm(), 3.0) << name << " " << icr.centre.transpose();
      EXPECT_NEAR(icr.dtheta_thesis, angle, 0.02 * angle) << name;
      // translation consistent with a rotation about the centre: t = c - R c
      const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
      EXPECT_LT((icr.translation - (centre - r * centre)).norm(), 1.0);
    }
  }
}

TEST(IcrRigid, PureTranslationHasZeroRotation) {
  FURROW_REQUIRE_SHARED_DATA("textures/gravel.png");
  const cv::Mat tex = test::load_texture("gravel.png");
  const cv::Rect crop(96, 136, 320, 240);
  const Correspondences c = track(tex(crop).clone(), test::shifted_crop(tex, 3.4, -2.1, crop));
  ASSERT_GT(c.from.size(), 80u);
  const IcrEstimate icr = estimate_icr(c.from, c.to);
  EXPECT_TRUE(std::isfinite(icr.dtheta));
  EXPECT_LT(std::fabs(icr.dtheta), 1e-3);
  EXPECT_NEAR(icr.translation.x(), 3.4, 0.05);
  EXPECT_NEAR(icr.translation.y(), -2.1, 0.05);
  EXPECT_TRUE(icr.centre.allFinite());
  const RigidMotion2D rm = fit_rigid_motion(c.from, c.to);
  EXPECT_LT(std::fabs(rm.angle), 1e-3);
  EXPECT_NEAR(rm.translation.x(), 3.4, 0.05);
  EXPECT_NEAR(rm.translation.y(), -2.1, 0.05);
  EXPECT_TRUE(rm.centre.allFinite());
}

// Property: as the rotation goes to zero (ICR to infinity) the estimate follows it continuously.
TEST(IcrRigid, ContinuousThroughStraightMotion) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 320.0);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<Eigen::Vector2d> from;
  for (int i = 0; i < 150; ++i) from.emplace_back(u(rng), 0.75 * u(rng));
  const Eigen::Vector2d t(0.5, -6.0);
  for (double angle : {2e-2, 5e-3, 1e-3, 1e-4, 1e-5, 0.0, -1e-5, -1e-4, -1e-3, -2e-2}) {
    const Eigen::Matrix2d r = Eigen::Rotation2Dd(angle).toRotationMatrix();
    std::vector<Eigen::Vector2d> to;
    for (const auto& p : from) to.push_back(r * p + t + Eigen::Vector2d(noise(rng), noise(rng)));
    const IcrEstimate icr = estimate_icr(from, to);
    ASSERT_TRUE(std::isfinite(icr.dtheta));
    ASSERT_TRUE(icr.translation.allFinite());
    ASSERT_TRUE(icr.centre.allFinite());
    EXPECT_NEAR(icr.dtheta, angle, 2e-4) << angle;
    EXPECT_LT((icr.translation - t).norm(), 0.1) << angle;
    const RigidMotion2D rm = fit_rigid_motion(from, to, RigidFitParams{});
    EXPECT_NEAR(rm.angle, angle, 1e-4) << angle;
    if (angle == 0.0) {
      // Exactly parallel bisectors without noise: no NaN, no centre.
      std::vector<Eigen::Vector2d> exact;
      for (const auto& p : from) exact.push_back(p + t);
      const IcrEstimate straight = estimate_icr(from, exact);
      EXPECT_EQ(straight.dtheta, 0.0);
      EXPECT_FALSE(straight.centre_valid);
      EXPECT_NEAR((straight.translation - t).norm(), 0.0, 1e-9);
      const RigidMotion2D rs = fit_rigid_motion(from, exact);
      EXPECT_FALSE(rs.centre_valid);
      EXPECT_NEAR(rs.angle, 0.0, 1e-12);
    }
  }
}

TEST(IcrRigid, RansacRejectsOutliersDeterministically) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Vector2d> from, to;
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(0.1).toRotationMatrix();
  for (int i = 0; i < 200; ++i) {
    from.emplace_back(u(rng), u(rng));
    to.push_back(r * from.back() + Eigen::Vector2d(0.2, 0.1));
    if (i % 4 == 0) to.back() += Eigen::Vector2d(u(rng), u(rng));  // 25 % gross outliers
  }
  RigidFitParams p;
  p.inlier_threshold = 0.01;
  const RigidMotion2D a = fit_rigid_motion(from, to, p);
  const RigidMotion2D b = fit_rigid_motion(from, to, p);
  EXPECT_NEAR(a.angle, 0.1, 1e-9);
  EXPECT_NEAR(a.translation.x(), 0.2, 1e-9);
  EXPECT_NEAR(a.inlier_ratio, 0.75, 0.02);
  EXPECT_EQ(a.angle, b.angle);
  EXPECT_EQ(a.inlier_mask, b.inlier_mask);
  EXPECT_LT(a.rms_residual, 1e-9);
  const Eigen::Vector2d c = a.centre;
  EXPECT_LT((r * c + Eigen::Vector2d(0.2, 0.1) - c).norm(), 1e-9);  // fixed point
}

// The lateral-gradient heading against what camera attitude does to projected ground flow: a
// height change scales both coordinates about the footprint, a roll makes forward displacements
// grow across y. The rigid motion itself must come back exactly; the bisector heading is bent.
// 150 ground points of a downward camera's footprint (body frame, m) moved by dtheta 0.004 rad and
// (0.043, 0.0015) m, then scaled by `scale` about `centre` (a height change: 1.01 = 6 mm lower at
// 0.6 m) and sheared by `roll` rad (at 0.6 m height the forward displacement grows across y).
constexpr double kAttitudeDtheta = 0.004;
Correspondences attitude_flow(unsigned seed, double scale, Eigen::Vector2d centre, double roll) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.51, 0.99), uy(-0.32, 0.32);
  const double tx = 0.043, ty = 0.0015;
  const double c = std::cos(kAttitudeDtheta), s = std::sin(kAttitudeDtheta);
  Correspondences out;
  for (int i = 0; i < 150; ++i) {
    const Eigen::Vector2d p(ux(rng), uy(rng));
    Eigen::Vector2d q(c * p.x() - s * p.y() + tx, s * p.x() + c * p.y() + ty);
    q = centre + scale * (q - centre);
    q.x() += tx * roll / 0.6 * p.y();
    out.from.push_back(p);
    out.to.push_back(q);
  }
  return out;
}

TEST(LateralGradient, BlindToHeightChangeAndRollShear) {
  const double dtheta = kAttitudeDtheta;
  Correspondences flow = attitude_flow(5, 1.01, Eigen::Vector2d(0.75, 0.0), 0.01);
  const std::vector<Eigen::Vector2d>& from = flow.from;
  std::vector<Eigen::Vector2d>& to = flow.to;
  const LateralHeading lh = heading_from_lateral_gradient(from, to, 0.01);
  ASSERT_TRUE(lh.valid);
  EXPECT_NEAR(lh.dtheta, dtheta, 1e-9);
  EXPECT_EQ(lh.used, 150);
  const IcrEstimate e = estimate_icr(from, to);
  std::cout << "bisector heading error " << e.dtheta - dtheta << " rad, lateral gradient "
            << lh.dtheta - dtheta << " rad\n";
  EXPECT_GT(std::abs(e.dtheta - dtheta), 1e-4);

  // Outliers (a few static shadow-corner tracks with zero flow) are dropped by the robust rounds.
  for (int i = 0; i < 15; ++i) to[i] = from[i];
  const LateralHeading robust = heading_from_lateral_gradient(from, to, 0.01);
  ASSERT_TRUE(robust.valid);
  EXPECT_NEAR(robust.dtheta, dtheta, 1e-6);
  EXPECT_LE(robust.used, 150 - 15);

  // No spread along x: not observable.
  std::vector<Eigen::Vector2d> line_from, line_to;
  for (int i = 0; i < 20; ++i) {
    line_from.emplace_back(0.75, -0.3 + 0.03 * i);
    line_to.emplace_back(0.79, -0.3 + 0.03 * i);
  }
  EXPECT_FALSE(heading_from_lateral_gradient(line_from, line_to, 0.01).valid);
}

// A height change alone (the frames 1 % apart in scale about a point of the footprint) bends the
// bisector heading; with compensate_scale the scale comes back and the rotation is exact again.
TEST(IcrRigid, ScaleCompensationRemovesHeightChange) {
  const double dtheta = kAttitudeDtheta, tx = 0.043, ty = 0.0015;
  const double c = std::cos(dtheta), s = std::sin(dtheta);
  const Correspondences flow = attitude_flow(9, 1.01, Eigen::Vector2d(0.72, 0.05), 0.0);
  const std::vector<Eigen::Vector2d>& from = flow.from;
  const std::vector<Eigen::Vector2d>& to = flow.to;
  const IcrEstimate plain = estimate_icr(from, to);
  EXPECT_GT(std::abs(plain.dtheta - dtheta), 1e-4);  // the bias this option exists for
  EXPECT_EQ(plain.scale, 1.0);

  IcrParams p;
  p.compensate_scale = true;
  const IcrEstimate e = estimate_icr(from, to, p);
  ASSERT_TRUE(e.valid);
  EXPECT_NEAR(e.scale, 1.01, 1e-9);
  EXPECT_NEAR(e.dtheta, dtheta, 1e-9);
  // The translation is that of the scale-free motion: q = R (centroid + s (p - centroid)) + t.
  for (std::size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2d ps = e.scale_centre + e.scale * (from[i] - e.scale_centre);
    const Eigen::Vector2d pred(c * ps.x() - s * ps.y() + e.translation.x(),
                               s * ps.x() + c * ps.y() + e.translation.y());
    EXPECT_LT((pred - to[i]).norm(), 1e-9);
  }

  // A rigid motion keeps scale 1 and the same heading as without the option; a few static
  // (zero-flow) outliers do not move the median scale.
  std::vector<Eigen::Vector2d> rigid_to;
  for (const auto& q : from) {
    rigid_to.emplace_back(c * q.x() - s * q.y() + tx, s * q.x() + c * q.y() + ty);
  }
  for (int i = 0; i < 10; ++i) rigid_to[i] = from[i];
  const IcrEstimate r = estimate_icr(from, rigid_to, p);
  EXPECT_NEAR(r.scale, 1.0, 1e-3);
  EXPECT_NEAR(r.dtheta, dtheta, 2e-5);
}

// Non-rigid flow (a 1.2 % height change between the frames, about a point off the footprint's
// centre, as under vibration) with 0.1 mm noise and 12 static (zero-flow) outliers, 40 draws: the
// fixed 2 mm threshold keeps only the part of the field where the scale's residual is small (about
// 40 of 150 vectors), so its heading is noisier; the threshold from the residuals' robust scale
// keeps the whole field (all but the outliers).
TEST(IcrRigid, RobustThresholdKeepsTheWholeNonRigidField) {
  RigidFitParams fixed;
  fixed.inlier_threshold = 0.002;
  RigidFitParams robust = fixed;
  robust.robust_threshold = true;
  double sq_fixed = 0.0, sq_robust = 0.0;
  int kept_fixed = 0, kept_robust = 0;
  const int draws = 40;
  for (int k = 0; k < draws; ++k) {
    Correspondences flow = attitude_flow(100 + k, 1.012, Eigen::Vector2d(0.75, 0.1), 0.0);
    std::mt19937 rng(k);
    std::normal_distribution<double> noise(0.0, 1e-4);
    for (auto& q : flow.to) q += Eigen::Vector2d(noise(rng), noise(rng));
    for (int i = 0; i < 12; ++i) flow.to[i] = flow.from[i];
    const RigidMotion2D a = fit_rigid_motion(flow.from, flow.to, fixed);
    const RigidMotion2D b = fit_rigid_motion(flow.from, flow.to, robust);
    ASSERT_TRUE(a.valid && b.valid);
    sq_fixed += std::pow(a.angle - kAttitudeDtheta, 2);
    sq_robust += std::pow(b.angle - kAttitudeDtheta, 2);
    kept_fixed += a.inliers;
    kept_robust += b.inliers;
    EXPECT_GE(b.inliers, 130) << k;
    for (int i = 0; i < 12; ++i) EXPECT_FALSE(b.inlier_mask[i]) << k << " " << i;
    EXPECT_EQ(fit_rigid_motion(flow.from, flow.to, robust).angle, b.angle);  // deterministic
  }
  const double rms_fixed = std::sqrt(sq_fixed / draws), rms_robust = std::sqrt(sq_robust / draws);
  std::cout << "heading RMS error: fixed 2 mm threshold " << rms_fixed << " rad ("
            << kept_fixed / draws << " inliers), robust " << rms_robust << " rad ("
            << kept_robust / draws << " inliers)\n";
  EXPECT_LT(rms_robust, 0.75 * rms_fixed);
  // A rigid field keeps its exact answer.
  const Correspondences rigid = attitude_flow(3, 1.0, Eigen::Vector2d(0.75, 0.1), 0.0);
  EXPECT_NEAR(fit_rigid_motion(rigid.from, rigid.to, robust).angle, kAttitudeDtheta, 1e-9);
}

}  // namespace
}  // namespace furrow::vo
