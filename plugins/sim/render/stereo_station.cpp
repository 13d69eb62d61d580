// SPDX-License-Identifier: Apache-2.0
#include "sim/render/stereo_station.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

namespace furrow::sim {

using detail::fractal_noise;
using detail::hash64;
using detail::hash_unit;

namespace {

using Vec3 = Eigen::Vector3d;

double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Ray / sphere: nearest positive distance along the unit direction, or -1.
double hit_sphere(const Vec3& o, const Vec3& d, const Vec3& centre, double radius) {
  const Vec3 oc = o - centre;
  const double b = oc.dot(d);
  const double disc = b * b - (oc.squaredNorm() - radius * radius);
  if (disc < 0) return -1;
  const double s = std::sqrt(disc);
  if (-b - s > 1e-9) return -b - s;
  return -b + s > 1e-9 ? -b + s : -1;
}

// Ray / axis-aligned box (slab test): entry distance and face normal, or -1.
double hit_box(const Vec3& o, const Vec3& d, const Vec3& lo, const Vec3& hi, Vec3* normal) {
  double t0 = -1e18, t1 = 1e18;
  int axis = -1;
  double sign = 0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < lo[a] || o[a] > hi[a]) return -1;
      continue;
    }
    double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
    double s = -1;
    if (ta > tb) {
      std::swap(ta, tb);
      s = 1;
    }
    if (ta > t0) {
      t0 = ta;
      axis = a;
      sign = s;
    }
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t0 <= 1e-9 || axis < 0) return -1;
  *normal = Vec3::Zero();
  (*normal)[axis] = sign;
  return t0;
}

// BGR albedos of the scene materials.
const Vec3 kSoil(0.16, 0.24, 0.34);
const Vec3 kGrass(0.10, 0.30, 0.18);
const Vec3 kFoliage(0.07, 0.20, 0.10);
const Vec3 kAutumn(0.05, 0.26, 0.55);   // orange-russet trees: hue ~ 25 deg
const Vec3 kRust(0.14, 0.24, 0.46);     // shed: hue ~ 19 deg, duller than the ball
const Vec3 kOrange(0.05, 0.36, 0.85);   // flowers: hue ~ 22 deg
const Vec3 kPink(0.55, 0.40, 0.85);     // flowers: hue ~ 340 deg, low saturation
const Vec3 kLitter(0.12, 0.18, 0.34);   // russet leaf litter: hue ~ 16 deg, dull
const Vec3 kTractor(0.20, 0.17, 0.15);
const Vec3 kTractorMin(-0.9, -0.45, 0.0), kTractorMax(0.45, 0.45, 1.10);
const Vec3 kMastMin(-0.02, -0.02, 1.10), kMastMax(0.02, 0.02, 1.40);

}  // namespace

StereoStation::StereoStation(StationParams params, BallParams ball)
    : params_(params), ball_(ball),
      camera_(params.width, params.height, params.focal_px, params.focal_px,
              0.5 * (params.width - 1), 0.5 * (params.height - 1)) {
  ProceduralTextureParams tp;
  tp.seed = params.seed;
  tp.texel_size_m = 0.004;
  tp.tile_size = 512;
  soil_ = std::make_shared<ProceduralGroundTexture>(tp);
  ideal_ = !params_.left_build && !params_.right_build && params_.rig_roll_rad == 0 &&
           params_.rig_pitch_rad == 0 && params_.readout_time_s <= 0 && !params_.draw_operator;
  auto build = [&](const std::optional<StationCameraBuild>& b, CameraModel& cam,
                   std::vector<double>& rays) {
    if (!b) {
      cam = camera_;
      return;
    }
    cam = CameraModel(params_.width, params_.height, b->fx, b->fy, b->cx, b->cy, b->distortion);
    if (b->distortion.is_zero()) return;
    // Undistorted ray of every pixel centre, once (Newton per pixel is too slow per frame).
    rays.resize(2 * static_cast<size_t>(params_.width) * params_.height);
    for (int y = 0; y < params_.height; ++y) {
      for (int x = 0; x < params_.width; ++x) {
        const Vec3 r = cam.ray({static_cast<double>(x), static_cast<double>(y)});
        const size_t i = 2 * (static_cast<size_t>(y) * params_.width + x);
        rays[i] = r.x();
        rays[i + 1] = r.y();
      }
    }
  };
  build(params_.left_build, left_cam_, left_rays_);
  build(params_.right_build, right_cam_, right_rays_);
}

Eigen::Isometry3d StereoStation::rig_T_camera_built(bool right) const {
  const std::optional<StationCameraBuild>& b = right ? params_.right_build : params_.left_build;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Vec3((right ? 0.5 : -0.5) * params_.baseline_m, 0, 0);
  if (b) {
    t.translation() += b->offset_m;
    t.linear() = (Eigen::AngleAxisd(b->yaw_rad, Vec3::UnitY()) *
                  Eigen::AngleAxisd(b->pitch_rad, Vec3::UnitX()) *
                  Eigen::AngleAxisd(b->roll_rad, Vec3::UnitZ()))
                     .toRotationMatrix();
  }
  return t;
}

Eigen::Isometry3d StereoStation::world_T_rig_built(double pan_rad) const {
  Eigen::Isometry3d t = world_T_rig(pan_rad);
  if (params_.rig_roll_rad != 0 || params_.rig_pitch_rad != 0) {
    t.linear() = (Eigen::AngleAxisd(params_.rig_roll_rad, Vec3::UnitX()) *
                  Eigen::AngleAxisd(params_.rig_pitch_rad, Vec3::UnitY()))
                     .toRotationMatrix() *
                 t.linear();
  }
  return t;
}

Eigen::Isometry3d StereoStation::world_T_rig(double pan_rad) const {
  Eigen::Matrix3d r;
  r.col(0) = Vec3(1, 0, 0);   // image right = world +x at pan 0
  r.col(1) = Vec3(0, 0, -1);  // image down
  r.col(2) = Vec3(0, 1, 0);   // optical axis = world +y at pan 0
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(pan_rad, Vec3::UnitZ()).toRotationMatrix() * r;
  t.translation() = Vec3(0, 0, params_.mount_height_m);
  return t;
}

Eigen::Isometry3d StereoStation::world_T_left(double pan_rad) const {
  return world_T_rig(pan_rad) * Eigen::Translation3d(-0.5 * params_.baseline_m, 0, 0);
}

Eigen::Isometry3d StereoStation::world_T_right(double pan_rad) const {
  return world_T_rig(pan_rad) * Eigen::Translation3d(0.5 * params_.baseline_m, 0, 0);
}

Eigen::Vector3d StereoStation::ball_world(const Eigen::Isometry3d& world_T_body) const {
  return world_T_body * ball_.position_body;
}

std::optional<Eigen::Vector2d> StereoStation::project_left(const Eigen::Vector3d& world,
                                                           double pan_rad) const {
  const Vec3 p = world_T_left(pan_rad).inverse() * world;
  if (p.z() <= 1e-9) return std::nullopt;
  return camera_.project(p);
}

std::optional<Eigen::Vector2d> StereoStation::project_right(const Eigen::Vector3d& world,
                                                            double pan_rad) const {
  const Vec3 p = world_T_right(pan_rad).inverse() * world;
  if (p.z() <= 1e-9) return std::nullopt;
  return camera_.project(p);
}

double StereoStation::sun_factor(double time_s) const {
  const double cloud = smoothstep(0.1, 0.4, detail::gradient_noise(time_s / params_.cloud_period_s, 0.5, hash64(params_.seed, 0x5c)));
  return 1.0 - params_.cloud_opacity * cloud;
}

double StereoStation::predicted_disparity(const Eigen::Vector3d& world, double pan_rad) const {
  const double z = (world_T_rig(pan_rad).inverse() * world).z();
  return camera_.fx() * params_.baseline_m / z;
}

Eigen::Vector3d StereoStation::shade_ray(const Vec3& o, const Vec3& d, double pixel_angle,
                                         const Vec3& ball_centre,
                                         const Eigen::Isometry3d& body_T_world,
                                         double sun_factor) const {
  const StationParams& p = params_;
  const Vec3 sun(std::cos(p.sun_elevation_rad) * std::cos(p.sun_azimuth_rad),
                 std::cos(p.sun_elevation_rad) * std::sin(p.sun_azimuth_rad),
                 std::sin(p.sun_elevation_rad));
  const double amb = p.ambient_fraction;
  double best = 1e18;
  int what = 0;  // 1 ball, 2 tractor, 3 ground, 4 hedge, 0 sky
  Vec3 normal(0, 0, 1);
  const double tb = hit_sphere(o, d, ball_centre, ball_.radius_m);
  if (tb > 0) {
    best = tb;
    what = 1;
  }
  const Vec3 ob = body_T_world * o, db = body_T_world.linear() * d;
  if (p.draw_tractor) {
    for (int k = 0; k < 2; ++k) {
      Vec3 nb;
      const double t = hit_box(ob, db, k ? kMastMin : kTractorMin, k ? kMastMax : kTractorMax, &nb);
      if (t > 0 && t < best) {
        best = t;
        what = 2;
        normal = body_T_world.linear().transpose() * nb;
      }
    }
  }
  if (p.draw_operator) {
    // The operator: a vertical cylinder in the body frame (ray in body coordinates ob, db).
    const Eigen::Vector2d c0 = ob.head<2>() - p.operator_body_xy;
    const Eigen::Vector2d dd = db.head<2>();
    const double qa = dd.squaredNorm();
    if (qa > 1e-12) {
      const double qb = 2 * c0.dot(dd), qc = c0.squaredNorm() - p.operator_radius_m * p.operator_radius_m;
      const double disc = qb * qb - 4 * qa * qc;
      if (disc >= 0) {
        const double t = (-qb - std::sqrt(disc)) / (2 * qa);
        const double z = ob.z() + t * db.z();
        if (t > 1e-9 && t < best && z >= 0 && z <= p.operator_height_m) {
          best = t;
          what = 5;
          const Eigen::Vector2d n2 = (c0 + t * dd).normalized();
          normal = body_T_world.linear().transpose() * Vec3(n2.x(), n2.y(), 0);
        }
      }
    }
  }
  // Hedge cylinder around the station (the ray starts inside it).
  const double a = d.head<2>().squaredNorm();
  double t_hedge = 1e18;
  if (a > 1e-12) {
    const double b = 2 * o.head<2>().dot(d.head<2>());
    const double c = o.head<2>().squaredNorm() - p.hedge_distance_m * p.hedge_distance_m;
    t_hedge = (-b + std::sqrt(std::max(0.0, b * b - 4 * a * c))) / (2 * a);
  }
  if (d.z() < -1e-9) {
    const double tg = -o.z() / d.z();
    if (tg < best && tg < t_hedge) {
      best = tg;
      what = 3;
    }
  }
  if (what == 0 && t_hedge < best) {
    const Vec3 h = o + t_hedge * d;
    const double phi = std::atan2(h.y(), h.x());
    const double s = phi * p.hedge_distance_m;  // arc length along the tree line
    const double top = 2.6 + 5.5 * std::max(0.0, fractal_noise(s / 7.0, 0.5, hash64(p.seed, 0x7ee), 3)) +
                       0.8 * fractal_noise(s / 1.5, 3.5, hash64(p.seed, 0x7ef), 2);
    if (h.z() < top) {
      best = t_hedge;
      what = 4;
    }
  }
  // Direct sun reaching a point: blocked by the ball or the tractor.
  auto sunlit = [&](const Vec3& x) {
    if (hit_sphere(x, sun, ball_centre, ball_.radius_m) > 0) return 0.0;
    if (p.draw_tractor) {
      Vec3 nb;
      const Vec3 xb = body_T_world * x, sb = body_T_world.linear() * sun;
      if (hit_box(xb, sb, kTractorMin, kTractorMax, &nb) > 0) return 0.0;
    }
    return 1.0;
  };
  const Vec3 x = o + best * d;
  switch (what) {
    case 1: {
      const Vec3 n = (x - ball_centre).normalized();
      const Vec3 half = (sun - d).normalized();
      const double lit = sun_factor * sunlit(x + 1e-6 * n);
      const double diffuse = amb * (0.6 + 0.4 * n.z()) + (1 - amb) * lit * std::max(0.0, n.dot(sun));
      const double spec = ball_.specular * lit * std::pow(std::max(0.0, n.dot(half)), ball_.shininess);
      return ball_.albedo_bgr * diffuse + Vec3::Constant(spec);
    }
    case 2: {
      const double lit = sun_factor * sunlit(x + 1e-6 * normal);
      return kTractor * (amb + (1 - amb) * lit * std::max(0.0, normal.dot(sun)) / sun.z());
    }
    case 3: {
      const double footprint = best * pixel_angle / std::max(0.02, -d.z());
      const double albedo = soil_->sample_point(x.x(), x.y(), footprint) / 0.36;
      const double fade = std::clamp(1.0 - footprint / 0.12, 0.0, 1.0);  // furrows vanish far away
      const bool field = x.x() >= 0 && x.y() >= 0 && x.x() <= p.field_size_m && x.y() <= p.field_size_m;
      Vec3 colour;
      if (field) {
        colour = kSoil * albedo * (1.0 + 0.22 * fade * std::sin(2 * M_PI * x.y() / 0.45));
        // Russet leaf litter patches.
        const double cx = std::floor(x.x()), cy = std::floor(x.y());
        const std::uint64_t h = hash64(p.seed, 0x1177, static_cast<std::uint64_t>(cx + 1000), static_cast<std::uint64_t>(cy + 1000));
        if (hash_unit(h) < 0.12) {
          const Vec3 c(cx + 0.2 + 0.6 * hash_unit(hash64(h, 1)), cy + 0.2 + 0.6 * hash_unit(hash64(h, 2)), 0);
          const double r = 0.12 + 0.15 * hash_unit(hash64(h, 3));
          const double w = smoothstep(r + footprint, r - footprint, (x - c).head<2>().norm());
          colour = (1 - w) * colour + w * kLitter * albedo;
        }
      } else {
        colour = kGrass * (0.7 + 0.3 * albedo);
        // Flowers: orange and pink discs in the grass.
        const double cell = 0.5;
        const double cx = std::floor(x.x() / cell), cy = std::floor(x.y() / cell);
        const std::uint64_t h = hash64(p.seed, 0xF10, static_cast<std::uint64_t>(cx + 1000), static_cast<std::uint64_t>(cy + 1000));
        if (hash_unit(h) < 0.25) {
          const Vec3 c((cx + hash_unit(hash64(h, 1))) * cell, (cy + hash_unit(hash64(h, 2))) * cell, 0);
          const double r = 0.03 + 0.04 * hash_unit(hash64(h, 3));
          const double w = smoothstep(r + footprint, r - footprint, (x - c).head<2>().norm());
          colour = (1 - w) * colour + w * (hash_unit(hash64(h, 4)) < 0.6 ? kOrange : kPink);
        }
      }
      const double lit = sun_factor * sunlit(x + Vec3(0, 0, 1e-6));
      return colour * (amb + (1 - amb) * lit);
    }
    case 5: {
      // Work clothes, dark blue-grey.
      const double lit = sun_factor * sunlit(x + 1e-6 * normal);
      return Vec3(0.16, 0.12, 0.10) * (amb + (1 - amb) * lit * std::max(0.0, normal.dot(sun)));
    }
    case 4: {
      const double phi = std::atan2(x.y(), x.x());
      const double s = phi * p.hedge_distance_m;
      const double leaf = 0.55 + 0.9 * std::max(0.0, 0.5 + 0.5 * fractal_noise(s / 0.4, x.z() / 0.4, hash64(p.seed, 0x1eaf), 3));
      Vec3 colour = kFoliage * leaf;
      const double autumn = smoothstep(0.25, 0.35, fractal_noise(s / 9.0, 1.7, hash64(p.seed, 0xa07), 2));
      colour = (1 - autumn) * colour + autumn * kAutumn * leaf;
      // Rust-red shed with plank lines, in view along the field diagonal.
      if (phi > 0.62 && phi < 0.74 && x.z() < 2.6) {
        const double plank = 0.85 + 0.15 * std::cos(2 * M_PI * x.z() / 0.25);
        colour = kRust * plank;
      }
      return colour * (amb + (1 - amb) * sun_factor * 0.8);
    }
    default: {
      const double elev = std::clamp(d.z(), -0.2, 1.0);
      const Vec3 horizon(0.85, 0.82, 0.78), zenith(0.80, 0.55, 0.35);
      Vec3 sky = horizon + std::clamp(elev * 2.0, 0.0, 1.0) * (zenith - horizon);
      if (d.z() > 0.01) {
        const double cloud = smoothstep(0.0, 0.35, fractal_noise(d.x() / d.z() * 0.8, d.y() / d.z() * 0.8, hash64(p.seed, 0xc1d), 4));
        sky = (1 - cloud) * sky + cloud * Vec3(0.92, 0.92, 0.92);
      }
      return sky * (0.85 + 0.15 * sun_factor);
    }
  }
}

cv::Mat StereoStation::render_view(const StationFrame& frame, bool right,
                                   std::uint64_t noise_seed) const {
  const StationParams& p = params_;
  const int w = p.width, h = p.height;
  const CameraModel& cam = right ? right_cam_ : left_cam_;
  const std::vector<double>& rays = right ? right_rays_ : left_rays_;
  const Eigen::Isometry3d rig_T_cam = rig_T_camera_built(right);
  const double t_cam = std::isnan(right ? frame.right_time_s : frame.left_time_s)
                           ? frame.time_s
                           : (right ? frame.right_time_s : frame.left_time_s);
  const Eigen::Vector3d& gain_bgr = right ? frame.right_gain_bgr : frame.left_gain_bgr;
  // Lighting: clouds passing the sun and auto-exposure drift, the same for both cameras (the
  // pair's time).
  const double sun_factor = this->sun_factor(frame.time_s);
  const double gain = 1.0 + p.gain_drift * detail::gradient_noise(frame.time_s / 6.0, 1.5, hash64(p.seed, 0x6a));
  const double fx = cam.fx(), fy = cam.fy(), cx = cam.cx(), cy = cam.cy();
  const bool distorted = !rays.empty();
  cv::Mat out(h, w, CV_8UC3);
  std::uint64_t state = noise_seed | 1;
  auto next_gauss = [&state]() {
    double s = 0;
    for (int k = 0; k < 3; ++k) {
      state ^= state >> 12;
      state ^= state << 25;
      state ^= state >> 27;
      const std::uint64_t bits = state * 0x2545F4914F6CDD1DULL;
      for (int q = 0; q < 4; ++q) s += static_cast<double>((bits >> (16 * q)) & 0xFFFF) / 65536.0;
    }
    return s - 6.0;
  };
  const double ccx = 0.5 * (w - 1), ccy = 0.5 * (h - 1);
  const double corner2 = ccx * ccx + ccy * ccy;
  for (int y = 0; y < h; ++y) {
    // This row's exposure: rig and tractor at that moment.
    const double t_row = t_cam + (y + 0.5 - 0.5 * h) * p.readout_time_s / h;
    double pan = frame.pan_rad;
    Eigen::Isometry3d world_T_body = frame.world_T_body;
    if (frame.state_at) frame.state_at(t_row, &pan, &world_T_body);
    const Eigen::Isometry3d world_T_camera = world_T_rig_built(pan) * rig_T_cam;
    const Eigen::Matrix3d r = world_T_camera.linear();
    const Vec3 o = world_T_camera.translation();
    const Vec3 ball_centre = ball_world(world_T_body);
    const Eigen::Isometry3d body_T_world = world_T_body.inverse();
    const Vec3 bc = world_T_camera.inverse() * ball_centre;
    Eigen::Vector2d ball_px(-1e9, -1e9);
    double ball_r_px = 0;
    if (bc.z() > ball_.radius_m) {
      ball_px = cam.project(bc);
      ball_r_px = fx * ball_.radius_m / std::sqrt(std::max(1e-9, bc.squaredNorm() - ball_.radius_m * ball_.radius_m)) * 1.15 + 2.0;
    }
    cv::Vec3b* row = out.ptr<cv::Vec3b>(y);
    for (int x = 0; x < w; ++x) {
      const bool near_ball = std::abs(x - ball_px.x()) <= ball_r_px && std::abs(y - ball_px.y()) <= ball_r_px;
      const int ss = near_ball ? 4 : 1;
      Vec3 radiance = Vec3::Zero();
      for (int sy = 0; sy < ss; ++sy) {
        for (int sx = 0; sx < ss; ++sx) {
          Vec3 ray;
          if (ss == 1) {
            if (distorted) {
              const size_t i = 2 * (static_cast<size_t>(y) * w + x);
              ray = Vec3(rays[i], rays[i + 1], 1.0);
            } else {
              ray = Vec3((x - cx) / fx, (y - cy) / fy, 1.0);
            }
          } else {
            const double u = x + (sx + 0.5) / ss - 0.5, v = y + (sy + 0.5) / ss - 0.5;
            ray = distorted ? cam.ray({u, v}) : Vec3((u - cx) / fx, (v - cy) / fy, 1.0);
          }
          const Vec3 d = (r * ray).normalized();
          radiance += shade_ray(o, d, 1.0 / fx, ball_centre, body_T_world, sun_factor);
        }
      }
      radiance /= ss * ss;
      const double rho2 = ((x - ccx) * (x - ccx) + (y - ccy) * (y - ccy)) / corner2;
      const double scale = p.white_level_dn * gain * (1.0 - p.vignetting * 0.5 * (rho2 + rho2 * rho2));
      for (int ch = 0; ch < 3; ++ch) {
        const double s = std::max(0.0, radiance[ch] * scale * gain_bgr[ch]);
        const double sigma = std::sqrt(p.read_noise_dn * p.read_noise_dn + s / p.conversion_gain_e_per_dn);
        row[x][ch] = static_cast<std::uint8_t>(std::clamp(s + sigma * next_gauss(), 0.0, 255.0) + 0.5);
      }
    }
  }
  return out;
}

StereoImages StereoStation::render(const StationFrame& frame) const {
  const std::uint64_t base = hash64(params_.seed, static_cast<std::uint64_t>(frame.index), 0x57e);
  return {render_view(frame, false, hash64(base, 1)), render_view(frame, true, hash64(base, 2))};
}

}  // namespace furrow::sim
