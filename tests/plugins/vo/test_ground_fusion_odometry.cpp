// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "vo/camera_fusion.hpp"
#include "vo/ground_projection.hpp"
#include "vo/odometry.hpp"

namespace furrow::vo {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(GroundProjection, ScaleModelRoundTripAndThesisFactors) {
  const GroundProjector g = GroundProjector::scale(ScaleModel{}, CameraMounting{0.75, 0.0, 0.0});
  const auto centre = g.pixel_to_body({320.0, 240.0});
  ASSERT_TRUE(centre);
  EXPECT_NEAR(centre->x(), 0.75, 1e-12);
  // 100 px up the image is 100 * 0.072 cm forward; 100 px right is 100 * 0.074 cm to the right.
  EXPECT_NEAR(g.pixel_to_body({320.0, 140.0})->x() - 0.75, 0.072, 1e-12);
  EXPECT_NEAR(g.pixel_to_body({420.0, 240.0})->y(), -0.074, 1e-12);
  const GroundProjector yawed = GroundProjector::scale(ScaleModel{}, CameraMounting{0.7, 0.1, 0.3});
  for (const cv::Point2d px :
       {cv::Point2d(0, 0), cv::Point2d(639, 479), cv::Point2d(100.5, 400.25)}) {
    const auto p = yawed.pixel_to_body(px);
    ASSERT_TRUE(p);
    const auto back = yawed.body_to_pixel(*p);
    ASSERT_TRUE(back);
    EXPECT_NEAR(back->x, px.x, 1e-9);
    EXPECT_NEAR(back->y, px.y, 1e-9);
  }
}

TEST(GroundProjection, TiltedFormulaMatchesRayPlaneIntersection) {
  const cv::Size image(320, 240);
  const double vfov = 40.0 * kPi / 180.0, hfov = 52.0 * kPi / 180.0;
  const double height = 0.6;
  const double tilt = tilt_from_principal_ray(height, 1.2);  // eq. 4.7
  EXPECT_NEAR(std::tan(tilt), 0.5, 1e-12);
  const PinholeModel cam = PinholeModel::from_fov(image, hfov, vfov, height, tilt);
  const CameraMounting mount{0.3, 0.05, 0.0};
  const GroundProjector g = GroundProjector::pinhole(cam, mount);

  // Independent construction: camera with optical axis +x, image right -y, image down -z, pitched
  // down by `tilt` about body +y; intersect the pixel's ray with the ground plane z = 0.
  const Eigen::Matrix3d pitch =
      Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Vector3d origin(mount.x, mount.y, height);
  for (double v = 0.0; v < 240.0; v += 17.5) {
    for (double u : {0.0, 80.0, 160.0, 251.3, 319.0}) {
      const Eigen::Vector3d ray =
          pitch * (Eigen::Vector3d::UnitX() - (u - cam.cx) / cam.fx * Eigen::Vector3d::UnitY() -
                   (v - cam.cy) / cam.fy * Eigen::Vector3d::UnitZ());
      ASSERT_LT(ray.z(), 0.0);
      const Eigen::Vector3d hit = origin + (-origin.z() / ray.z()) * ray;
      const auto p = g.pixel_to_body({u, v});
      ASSERT_TRUE(p);
      EXPECT_NEAR(p->x(), hit.x(), 1e-9) << u << "," << v;
      EXPECT_NEAR(p->y(), hit.y(), 1e-9) << u << "," << v;
      const auto back = g.body_to_pixel(*p);
      ASSERT_TRUE(back);
      EXPECT_NEAR(back->x, u, 1e-6);
      EXPECT_NEAR(back->y, v, 1e-6);
    }
    // Eq. 4.8-4.9 on the central column: forward distance from the camera foot point.
    const auto d = forward_distance(v, image.height, vfov, height, tilt);
    ASSERT_TRUE(d);
    EXPECT_NEAR(mount.x + *d, g.pixel_to_body({cam.cx, v})->x(), 1e-9) << v;
  }
  EXPECT_NEAR(*forward_distance(120.0, 240, vfov, height, tilt), 1.2, 1e-12);  // principal ray
  // Above the horizon there is no ground point.
  const PinholeModel flat = PinholeModel::from_fov(image, hfov, vfov, height, 0.05);
  EXPECT_FALSE(GroundProjector::pinhole(flat, mount).pixel_to_body({160.0, 0.0}));
  EXPECT_FALSE(forward_distance(0.0, 240, vfov, height, 0.05));
}

std::vector<Track> synthetic_tracks(const GroundProjector& g, double dx, double dy, double dtheta,
                                    const std::vector<Eigen::Vector2d>& ground) {
  // A static ground point p (body k) is at q = R^T (p - t) in body k+1.
  const Eigen::Matrix2d r = Eigen::Rotation2Dd(dtheta).toRotationMatrix();
  std::vector<Track> tracks;
  std::int64_t id = 0;
  for (const auto& p : ground) {
    const Eigen::Vector2d q = r.transpose() * (p - Eigen::Vector2d(dx, dy));
    const auto a = g.body_to_pixel(p), b = g.body_to_pixel(q);
    if (!a || !b) continue;
    Track t;
    t.prev_pt = cv::Point2f(static_cast<float>(a->x), static_cast<float>(a->y));
    t.cur_pt = cv::Point2f(static_cast<float>(b->x), static_cast<float>(b->y));
    t.id = id++;
    tracks.push_back(t);
  }
  return tracks;
}

TEST(GroundProjection, FlowFieldToBodyMotion) {
  const double dx = 0.021, dy = -0.004, dtheta = 0.012;
  // Downward camera, scale model, 75 cm ahead of the axle.
  const GroundProjector down = GroundProjector::scale(ScaleModel{}, CameraMounting{0.75, 0.0, 0.0});
  std::vector<Eigen::Vector2d> near_ground;
  for (double x = 0.66; x <= 0.84; x += 0.01)
    for (double y = -0.1; y <= 0.1; y += 0.01) near_ground.emplace_back(x, y);
  RigidFitParams fit;
  fit.inlier_threshold = 5e-4;
  const BodyMotion m = estimate_body_motion(
      project_flow(synthetic_tracks(down, dx, dy, dtheta, near_ground), down), fit);
  ASSERT_TRUE(m.valid);
  EXPECT_NEAR(m.dx, dx, 2e-5);
  EXPECT_NEAR(m.dy, dy, 2e-5);
  EXPECT_NEAR(m.dtheta, dtheta, 2e-4);
  EXPECT_GT(m.displacements.size(), 300u);

  // Forward tilted pinhole camera.
  const PinholeModel cam =
      PinholeModel::from_fov({320, 240}, 1.0, 0.78, 0.6, tilt_from_principal_ray(0.6, 1.5));
  const GroundProjector fwd = GroundProjector::pinhole(cam, CameraMounting{0.2, 0.0, 0.0});
  std::vector<Eigen::Vector2d> far_ground;
  for (double x = 1.0; x <= 3.0; x += 0.1)
    for (double y = -0.6; y <= 0.6; y += 0.1) far_ground.emplace_back(x, y);
  fit.inlier_threshold = 5e-3;
  const BodyMotion f = estimate_body_motion(
      project_flow(synthetic_tracks(fwd, dx, dy, dtheta, far_ground), fwd), fit);
  ASSERT_TRUE(f.valid);
  EXPECT_NEAR(f.dx, dx, 1e-4);
  EXPECT_NEAR(f.dy, dy, 1e-4);
  EXPECT_NEAR(f.dtheta, dtheta, 1e-4);
}

DisplacementMeasurement measurement(double x, double y, double vx, double vy) {
  DisplacementMeasurement m;
  m.value = Eigen::Vector2d(x, y);
  m.variance = Eigen::Vector2d(vx, vy);
  m.count = 10;
  m.valid = true;
  return m;
}

TEST(CameraFusion, InverseVarianceWeights) {
  const auto down = measurement(0.010, 0.001, 1e-6, 4e-6);
  const auto fwd = measurement(0.014, -0.001, 3e-6, 1e-6);
  const FusedDisplacement f = fuse(down, fwd);
  ASSERT_TRUE(f.valid);
  // eq. 4.10: q = q1 + s1^2/(s1^2 + s2^2) (q2 - q1)
  EXPECT_NEAR(f.value.x(), 0.010 + 0.25 * 0.004, 1e-12);
  EXPECT_NEAR(f.value.y(), 0.001 + 0.8 * -0.002, 1e-12);
  EXPECT_NEAR(f.weight_first.x(), 0.75, 1e-12);
  EXPECT_NEAR(f.weight_first.y(), 0.2, 1e-12);
  for (int a = 0; a < 2; ++a) {
    EXPECT_LT(f.variance[a], down.variance[a]);
    EXPECT_LT(f.variance[a], fwd.variance[a]);
    EXPECT_NEAR(1.0 / f.variance[a], 1.0 / down.variance[a] + 1.0 / fwd.variance[a], 1e-3);
  }
  const FusedDisplacement many = fuse(std::vector<DisplacementMeasurement>{down, fwd});
  EXPECT_NEAR((many.value - f.value).norm(), 0.0, 1e-12);
  // An invalid camera is ignored.
  DisplacementMeasurement blind;
  const FusedDisplacement one = fuse(down, blind);
  ASSERT_TRUE(one.valid);
  EXPECT_NEAR((one.value - down.value).norm(), 0.0, 1e-15);
  EXPECT_FALSE(fuse(blind, blind).valid);
}

TEST(CameraFusion, FlowStatistics) {
  std::vector<Eigen::Vector2d> d = {{0.010, 0.0}, {0.011, 0.001}, {0.009, -0.001}, {0.5, 0.0}};
  FusionParams p;
  const DisplacementMeasurement m = summarize_displacements(d, p);
  ASSERT_TRUE(m.valid);
  EXPECT_EQ(m.count, 4);
  EXPECT_NEAR(m.median.x(), 0.0105, 1e-12);
  EXPECT_NEAR(m.mean.x(), 0.5300 / 4, 1e-12);
  EXPECT_EQ(m.value, m.median);
  p.variance = VarianceMode::kOfMean;
  const DisplacementMeasurement of_mean = summarize_displacements(d, p);
  EXPECT_NEAR(of_mean.variance.x() * 4, m.variance.x(), 1e-15);
  EXPECT_FALSE(summarize_displacements({}, p).valid);
  EXPECT_FALSE(summarize_displacements({{0.01, 0.0}}, p).valid);
}

TEST(Odometry, ConstantCurvatureDrawsCircle) {
  const double ds = 0.01, dtheta = 0.002;  // R = 5 m
  const int steps = static_cast<int>(std::round(2.0 * kPi / dtheta));
  for (IntegrationModel model :
       {IntegrationModel::kThesis, IntegrationModel::kMidpoint, IntegrationModel::kExactArc}) {
    OdometryIntegrator odo(model);
    OdometryIncrement inc;
    inc.ds = ds;
    inc.dtheta = dtheta;
    inc.covariance = Eigen::Vector2d(1e-8, 1e-8).asDiagonal();
    std::vector<Eigen::Vector2d> pts{Eigen::Vector2d::Zero()};
    double last_trace = 0.0, last_tt = 0.0;
    for (int k = 0; k < steps; ++k) {
      ASSERT_TRUE(odo.integrate(inc));
      pts.emplace_back(odo.pose().x, odo.pose().y);
      const Eigen::Matrix3d& p = odo.covariance();
      EXPECT_GE(p.trace(), last_trace);
      EXPECT_GE(p(2, 2), last_tt);
      EXPECT_GE(p.eigenvalues().real().minCoeff(), -1e-15);
      last_trace = p.trace();
      last_tt = p(2, 2);
    }
    // Circle through the points: centre on the start's left (the heading of the first chord
    // depends on the model), radius from the chord geometry.
    const double expected_radius =
        model == IntegrationModel::kExactArc ? ds / dtheta : ds / (2.0 * std::sin(dtheta / 2.0));
    const Eigen::Vector2d a = pts[0], b = pts[steps / 4], c = pts[steps / 2];
    // Circumcentre of a, b, c.
    const double d =
        2.0 * (a.x() * (b.y() - c.y()) + b.x() * (c.y() - a.y()) + c.x() * (a.y() - b.y()));
    const Eigen::Vector2d centre(
        (a.squaredNorm() * (b.y() - c.y()) + b.squaredNorm() * (c.y() - a.y()) +
         c.squaredNorm() * (a.y() - b.y())) /
            d,
        (a.squaredNorm() * (c.x() - b.x()) + b.squaredNorm() * (a.x() - c.x()) +
         c.squaredNorm() * (b.x() - a.x())) /
            d);
    for (const auto& q : pts) EXPECT_NEAR((q - centre).norm(), expected_radius, 1e-7);
    EXPECT_NEAR(expected_radius, 5.0, 1e-5);
    if (model == IntegrationModel::kExactArc) {
      EXPECT_NEAR(centre.x(), 0.0, 1e-9);
      EXPECT_NEAR(centre.y(), 5.0, 1e-9);
    }
    EXPECT_NEAR(odo.distance(), steps * ds, 1e-9);
  }
}

TEST(Odometry, JacobianMatchesNumeric) {
  for (IntegrationModel model :
       {IntegrationModel::kThesis, IntegrationModel::kMidpoint, IntegrationModel::kExactArc}) {
    const Pose2D start{1.0, -2.0, 0.7};
    const double ds = 0.3, dt = 0.4, h = 1e-6;
    auto step = [&](Pose2D s, double a, double b) {
      OdometryIntegrator o(model, s);
      o.integrate(OdometryIncrement{a, b, Eigen::Matrix2d::Zero()});
      return Eigen::Vector3d(o.pose().x, o.pose().y, o.pose().theta);
    };
    // Increment covariance only: P' = G Q G^T, check G numerically through a unit Q.
    OdometryIntegrator o(model, start);
    o.integrate(OdometryIncrement{ds, dt, Eigen::Matrix2d::Identity()});
    Eigen::Matrix<double, 3, 2> g;
    g.col(0) = (step(start, ds + h, dt) - step(start, ds - h, dt)) / (2 * h);
    g.col(1) = (step(start, ds, dt + h) - step(start, ds, dt - h)) / (2 * h);
    EXPECT_LT((o.covariance() - g * g.transpose()).cwiseAbs().maxCoeff(), 1e-7);
  }
}

}  // namespace
}  // namespace furrow::vo
