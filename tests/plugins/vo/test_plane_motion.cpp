// SPDX-License-Identifier: Apache-2.0
// Ground-plane homography motion (plane_motion.hpp): a camera over flat ground, tilted (roll and
// pitch up to 25 deg, as the lab-floor recording) and changing height, seen through known
// geometry. The heading change is the rotation about the vertical; the height ratio and the
// ground displacement come back with it.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <random>
#include <vector>

#include "vo/plane_motion.hpp"
#include "vo/rigid_motion.hpp"

namespace furrow::vo {
namespace {

struct CameraPose {
  Eigen::Matrix3d world_R_cam;
  Eigen::Vector3d centre;  // world, z up, ground z = 0
};

// A camera looking down with the image top along world +x at yaw 0, then rolled / pitched.
CameraPose camera(double yaw, double roll, double pitch, Eigen::Vector3d centre) {
  Eigen::Matrix3d nadir;
  nadir.col(0) = Eigen::Vector3d(0, -1, 0);  // image right = world right (-y)
  nadir.col(1) = Eigen::Vector3d(-1, 0, 0);  // image down = world backwards
  nadir.col(2) = Eigen::Vector3d(0, 0, -1);  // optical axis down
  const Eigen::Matrix3d r = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                             Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()) *
                             Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()))
                                .toRotationMatrix();
  return {r * nadir, centre};
}

const cv::Matx33d kK(471.0, 0.0, 159.5, 0.0, 471.0, 119.5, 0.0, 0.0, 1.0);

bool project(const CameraPose& c, const Eigen::Vector3d& w, cv::Point2f& px) {
  const Eigen::Vector3d x = c.world_R_cam.transpose() * (w - c.centre);
  if (x.z() <= 1e-6) return false;
  px = cv::Point2f(static_cast<float>(kK(0, 0) * x.x() / x.z() + kK(0, 2)),
                   static_cast<float>(kK(1, 1) * x.y() / x.z() + kK(1, 2)));
  return px.x >= 0 && px.y >= 0 && px.x <= 319 && px.y <= 239;
}

struct Pair {
  std::vector<cv::Point2f> prev, cur;
};

// Ground points seen by camera a, where camera b sees them; pixel noise sigma.
Pair correspondences(const CameraPose& a, const CameraPose& b, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 319.0), v(0.0, 239.0);
  std::normal_distribution<double> noise(0.0, sigma);
  Pair p;
  while (p.prev.size() < 150) {
    const Eigen::Vector3d ray = a.world_R_cam * Eigen::Vector3d((u(rng) - kK(0, 2)) / kK(0, 0),
                                                                 (v(rng) - kK(1, 2)) / kK(1, 1), 1.0);
    if (ray.z() >= -1e-6) continue;
    const Eigen::Vector3d g = a.centre + ray * (-a.centre.z() / ray.z());
    cv::Point2f pa, pb;
    if (!project(a, g, pa) || !project(b, g, pb)) continue;
    p.prev.push_back(pa + cv::Point2f(static_cast<float>(noise(rng)), static_cast<float>(noise(rng))));
    p.cur.push_back(pb + cv::Point2f(static_cast<float>(noise(rng)), static_cast<float>(noise(rng))));
  }
  return p;
}

cv::Vec3d to_cv(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

TEST(PlaneMotion, RecoversHeadingHeightAndGroundMotionUnderTilt) {
  const double dyaw = 0.02;
  const CameraPose a = camera(0.3, 0.35, -0.2, Eigen::Vector3d(1.0, 2.0, 0.60));
  const CameraPose b = camera(0.3 + dyaw, 0.37, -0.19, Eigen::Vector3d(1.004, 2.003, 0.606));
  // The true normal (towards the ground) and forward direction in camera a's frame.
  const Eigen::Vector3d n = a.world_R_cam.transpose() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d fwd = a.world_R_cam.transpose() * Eigen::Vector3d(std::cos(0.3), std::sin(0.3), 0);
  // The rotation about the vertical between the two attitudes (their roll and pitch change too, so
  // this differs from the Euler yaw difference dyaw by a second-order term).
  const Eigen::Matrix3d inc = b.world_R_cam * a.world_R_cam.transpose();
  const Eigen::Quaterniond q(inc);
  const double vertical_twist = 2.0 * std::atan2(q.z(), q.w());
  std::cout << "rotation about the vertical " << vertical_twist << " rad, Euler yaw change " << dyaw
            << " rad\n";
  for (const double sigma : {0.0, 0.1}) {
    const Pair p = correspondences(a, b, sigma, 7);
    const PlaneMotion m = estimate_plane_motion(p.prev, p.cur, kK, to_cv(n), to_cv(fwd));
    ASSERT_TRUE(m.valid) << sigma;
    const double tol = sigma == 0.0 ? 1e-6 : 1e-3;
    EXPECT_NEAR(m.dtheta, vertical_twist, tol) << sigma;
    EXPECT_NEAR(m.height_ratio, 0.606 / 0.60, sigma == 0.0 ? 1e-6 : 2e-3) << sigma;
    // Ground displacement in the heading frame of a (forward, left), units of a's height.
    const Eigen::Vector2d d(0.004, 0.003);
    const Eigen::Vector2d expect(std::cos(0.3) * d.x() + std::sin(0.3) * d.y(),
                                 -std::sin(0.3) * d.x() + std::cos(0.3) * d.y());
    EXPECT_NEAR(m.ground.x() * 0.60, expect.x(), sigma == 0.0 ? 1e-6 : 1e-3) << sigma;
    EXPECT_NEAR(m.ground.y() * 0.60, expect.y(), sigma == 0.0 ? 1e-6 : 1e-3) << sigma;
  }
}

// Roll 20 deg with a roll and pitch change between the frames, against the Euler yaw change (what
// a motion-capture heading is): the homography with the nominal (straight-down) normal, as
// vo.homography uses it, against a 2-D rigid fit of the pixels. (The twist about the true
// vertical is a different quantity here: it differs from the Euler yaw change by a second-order
// term of the tilt and its change, printed.)
TEST(PlaneMotion, HeadingAboutTheVerticalUnderRollChanges) {
  const double dyaw = 0.015;
  const CameraPose a = camera(0.0, 0.35, 0.0, Eigen::Vector3d(0.0, 0.0, 0.5));
  const CameraPose b = camera(dyaw, 0.36, 0.01, Eigen::Vector3d(0.003, 0.0, 0.5));
  const Pair p = correspondences(a, b, 0.05, 3);
  const Eigen::Vector3d n = a.world_R_cam.transpose() * Eigen::Vector3d(0, 0, -1);
  const Eigen::Vector3d fwd = a.world_R_cam.transpose() * Eigen::Vector3d(1, 0, 0);
  const PlaneMotion truth_normal = estimate_plane_motion(p.prev, p.cur, kK, to_cv(n), to_cv(fwd));
  const PlaneMotion nominal = estimate_plane_motion(
      p.prev, p.cur, kK, ground_normal_for_tilt(M_PI / 2), forward_for_tilt(M_PI / 2));
  std::vector<Eigen::Vector2d> from, to;
  for (std::size_t i = 0; i < p.prev.size(); ++i) {
    from.emplace_back(p.prev[i].x, p.prev[i].y);
    to.emplace_back(p.cur[i].x, p.cur[i].y);
  }
  const RigidMotion2D rigid = fit_rigid_motion(from, to, {});
  ASSERT_TRUE(truth_normal.valid && nominal.valid && rigid.valid);
  // Image coordinates (v down): the pixel rotation angle is the heading change.
  std::cout << "error against the Euler yaw change: homography about the true vertical "
            << truth_normal.dtheta - dyaw << " rad, with the nominal (straight down) normal "
            << nominal.dtheta - dyaw
            << " rad, 2-D rigid fit of the pixels " << rigid.angle - dyaw << " rad\n";
  EXPECT_LT(std::abs(nominal.dtheta - dyaw), 0.5 * std::abs(rigid.angle - dyaw));
  EXPECT_LT(std::abs(nominal.dtheta - dyaw), 3e-4);
}

TEST(PlaneMotion, KnownNormalDecompositionIsExactAndRejectsNonsense) {
  const Eigen::Matrix3d r = Eigen::AngleAxisd(0.1, Eigen::Vector3d(0.2, -0.3, 1).normalized())
                                .toRotationMatrix();
  const Eigen::Vector3d n = Eigen::Vector3d(0.1, 0.2, 1).normalized();
  const Eigen::Vector3d t(0.02, -0.01, 0.03);
  const Eigen::Matrix3d h = 2.5 * (r + t * n.transpose());
  cv::Matx33d hc, rc;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) hc(i, j) = h(i, j);
  }
  cv::Vec3d tc;
  ASSERT_TRUE(decompose_with_normal(hc, to_cv(n), rc, tc));
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(tc[i], t(i), 1e-12);
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(rc(i, j), r(i, j), 1e-12);
  }
  EXPECT_NEAR(twist_angle(rc, to_cv(r.col(2).normalized())), twist_angle(rc, to_cv(r.col(2))), 1e-12);
  // Too few points, all points equal: no estimate, no NaN.
  std::vector<cv::Point2f> few(3, cv::Point2f(1, 1));
  EXPECT_FALSE(estimate_plane_motion(few, few, kK, ground_normal_for_tilt(M_PI / 2),
                                     forward_for_tilt(M_PI / 2))
                   .valid);
  std::vector<cv::Point2f> same(50, cv::Point2f(100, 100));
  const PlaneMotion m = estimate_plane_motion(same, same, kK, ground_normal_for_tilt(M_PI / 2),
                                              forward_for_tilt(M_PI / 2));
  EXPECT_FALSE(m.valid);
  EXPECT_TRUE(std::isfinite(m.dtheta));
}

}  // namespace
}  // namespace furrow::vo
