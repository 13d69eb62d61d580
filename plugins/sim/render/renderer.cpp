// SPDX-License-Identifier: Apache-2.0
#include "sim/render/renderer.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

#include "sim/render/simd_internal.hpp"
#include "sim/render/terrain.hpp"

namespace furrow::sim {

using detail::hash64;
using detail::hash_unit;

namespace {

constexpr int kGridStep = 16;      // illumination grid spacing, pixels
constexpr int kCloudEvery = 4;     // cloud field evaluated every this many grid nodes
constexpr int kGaussBits = 12;     // inverse-CDF table size for the sensor noise
constexpr double kSunDiameterRad = 0.0093;
constexpr double kMaxRangeM = 400.0;  // farther ground counts as sky

double inverse_normal_cdf(double p) {
  double lo = -9, hi = 9;
  for (int i = 0; i < 80; ++i) {
    const double mid = 0.5 * (lo + hi);
    (0.5 * std::erfc(-mid / std::sqrt(2.0)) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

// Planar body motion as an isometry (forward, left, yaw).
Eigen::Isometry3d planar_motion(double dx, double dy, double dyaw) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(dx, dy, 0);
  return t;
}

using Polygon = std::vector<Eigen::Vector2d>;

// Convex hull (counter-clockwise), Andrew's monotone chain.
Polygon convex_hull(Polygon p) {
  std::sort(p.begin(), p.end(), [](const auto& a, const auto& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  Polygon h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  h.resize(k > 1 ? k - 1 : k);
  return h;
}

// Signed distance to a convex CCW polygon: negative inside.
double signed_distance(const Polygon& poly, const Eigen::Vector2d& q) {
  bool inside = true;
  double best = 1e18;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[(i + 1) % poly.size()];
    const Eigen::Vector2d e = b - a, w = q - a;
    if (e.x() * w.y() - e.y() * w.x() < 0) inside = false;
    const double t = std::clamp(w.dot(e) / std::max(e.squaredNorm(), 1e-18), 0.0, 1.0);
    best = std::min(best, (w - t * e).norm());
  }
  return inside ? -best : best;
}

double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

}  // namespace

Eigen::Isometry3d perturbed(const Eigen::Isometry3d& world_T_body, const PosePerturbation& p) {
  Eigen::Isometry3d d = Eigen::Isometry3d::Identity();
  d.linear() = (Eigen::AngleAxisd(p.roll_rad, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(p.pitch_rad, Eigen::Vector3d::UnitY()))
                   .toRotationMatrix();
  d.translation() = Eigen::Vector3d(0, 0, p.dz_m);
  return world_T_body * d;
}

// ---------------------------------------------------------------------------------------------

VibrationGenerator::VibrationGenerator(const VibrationParams& params, std::uint64_t seed) {
  auto init = [&](Channel& c, double stddev, std::uint64_t tag) {
    c.amplitude = stddev * std::sqrt(2.0 / kTerms);  // std of a sum of kTerms sinusoids
    const double lo = std::log(params.min_frequency_hz), hi = std::log(params.max_frequency_hz);
    for (int i = 0; i < kTerms; ++i) {
      const double f = std::exp(lo + (hi - lo) * hash_unit(hash64(seed, tag, i, 1)));
      c.omega[i] = 2 * M_PI * f;
      c.phase[i] = 2 * M_PI * hash_unit(hash64(seed, tag, i, 2));
    }
  };
  init(height_, params.height_std_m, 0x4e16);
  init(roll_, params.roll_std_rad, 0x2011);
  init(pitch_, params.pitch_std_rad, 0x917c);
}

double VibrationGenerator::Channel::value(double t) const {
  double s = 0;
  for (int i = 0; i < kTerms; ++i) s += std::sin(omega[i] * t + phase[i]);
  return amplitude * s;
}

PosePerturbation VibrationGenerator::at(double t) const {
  return {height_.value(t), roll_.value(t), pitch_.value(t)};
}

// ---------------------------------------------------------------------------------------------

CameraSetup tractor_downward_setup() {
  Distortion d{-0.08, 0.02, 0.0005, -0.0003, 0.0};
  return {CameraModel(640, 480, 600.0, 600.0, 319.5, 239.5, d), downward_mount(0.75, 0.60)};
}

CameraSetup rover_downward_setup(int width, int height) {
  const double h = 0.50;
  const double fx = width * h / 0.23, fy = height * h / 0.17;
  return {CameraModel(width, height, fx, fy, 0.5 * (width - 1), 0.5 * (height - 1)),
          downward_mount(-0.15, h)};  // thesis 4.3.1: at the back of the rover
}

CameraSetup forward_tilted_setup() {
  const double height = 1.0, distance = 3.0;
  Distortion d{-0.08, 0.02, 0.0, 0.0, 0.0};
  return {CameraModel(640, 480, 600.0, 600.0, 319.5, 239.5, d),
          camera_mount({0.9, 0.0, height}, tilt_from_height_and_distance(height, distance))};
}

// ---------------------------------------------------------------------------------------------

GroundCameraRenderer::GroundCameraRenderer(CameraSetup setup,
                                           std::shared_ptr<const GroundTexture> texture,
                                           RealismParams realism, std::uint64_t seed)
    : setup_(std::move(setup)), texture_(std::move(texture)), realism_(realism), seed_(seed) {
  assert(texture_);
  const CameraModel& cam = setup_.camera;
  const int w = cam.width(), h = cam.height();
  ray_x_.resize(static_cast<size_t>(w) * h);
  ray_y_.resize(ray_x_.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d r = cam.ray({static_cast<double>(x), static_cast<double>(y)});
      ray_x_[static_cast<size_t>(y) * w + x] = static_cast<float>(r.x());
      ray_y_[static_cast<size_t>(y) * w + x] = static_cast<float>(r.y());
    }
  }
  grid_w_ = (w - 1) / kGridStep + 2;
  grid_h_ = (h - 1) / kGridStep + 2;
  const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
  const double corner2 = cx * cx + cy * cy;
  for (int j = 0; j < grid_h_; ++j) {
    for (int i = 0; i < grid_w_; ++i) {
      const double px = i * kGridStep, py = j * kGridStep;
      const Eigen::Vector3d r = cam.ray({px, py});
      node_ray_x_.push_back(static_cast<float>(r.x()));
      node_ray_y_.push_back(static_cast<float>(r.y()));
      const double rho2 = ((px - cx) * (px - cx) + (py - cy) * (py - cy)) / corner2;
      vignette_.push_back(static_cast<float>(1.0 - realism_.vignetting * 0.5 * (rho2 + rho2 * rho2)));
    }
  }
  if (realism_.lens_dust_spots > 0 && realism_.lens_dust_opacity > 0) {
    // Out-of-focus dust on the lens: each spot a Gaussian dimming fixed in the image.
    const double scale = w / 640.0;
    for (int k = 0; k < realism_.lens_dust_spots; ++k) {
      const double sx = w * hash_unit(hash64(seed_, 0xd057, k, 1));
      const double sy = h * hash_unit(hash64(seed_, 0xd057, k, 2));
      const double rad =
          realism_.lens_dust_radius_px * scale * (0.5 + hash_unit(hash64(seed_, 0xd057, k, 3)));
      const double depth = realism_.lens_dust_opacity * (0.4 + 0.6 * hash_unit(hash64(seed_, 0xd057, k, 4)));
      for (int j = 0; j < grid_h_; ++j) {
        for (int i = 0; i < grid_w_; ++i) {
          const double dx = i * kGridStep - sx, dy = j * kGridStep - sy;
          vignette_[static_cast<size_t>(j) * grid_w_ + i] *=
              static_cast<float>(1.0 - depth * std::exp(-(dx * dx + dy * dy) / (rad * rad)));
        }
      }
    }
  }
  const int cw = (grid_w_ - 1) / kCloudEvery + 2, ch = (grid_h_ - 1) / kCloudEvery + 2;
  for (int j = 0; j < ch; ++j) {
    for (int i = 0; i < cw; ++i) {
      const Eigen::Vector3d r = cam.ray({double(i * kCloudEvery * kGridStep), double(j * kCloudEvery * kGridStep)});
      cloud_ray_x_.push_back(r.x());
      cloud_ray_y_.push_back(r.y());
    }
  }
  gauss_.resize(1 << kGaussBits);
  for (size_t i = 0; i < gauss_.size(); ++i)
    gauss_[i] = static_cast<float>(inverse_normal_cdf((i + 0.5) / gauss_.size()));
  blurred_.resize(w);
  row_gain_.resize(grid_w_);
  pixel_gain_.resize(w);
  noise_.resize(w);
  noise_words_.resize(2 * ((w + 4) / 5));  // this row and the next
  gain_grid_.resize(static_cast<size_t>(grid_w_) * grid_h_);
  row_dx_.resize(w);
  row_dy_.resize(w);
  row_fp_.resize(w);
  row_sky_.resize(w);
}

void GroundCameraRenderer::set_terrain(std::shared_ptr<const Terrain> terrain) {
  terrain_ = std::move(terrain);
}

Eigen::Isometry3d GroundCameraRenderer::world_T_camera(const FrameState& frame) const {
  return perturbed(frame.world_T_body, frame.perturbation) * setup_.body_T_camera;
}

Eigen::Vector2d GroundCameraRenderer::blur_vector(const FrameState& frame) const {
  const double half = 0.5 * realism_.exposure_time_s;
  if (half <= 0) return Eigen::Vector2d::Zero();
  const CameraModel& cam = setup_.camera;
  const Eigen::Isometry3d body = perturbed(frame.world_T_body, frame.perturbation);
  const Eigen::Vector2d centre(0.5 * (cam.width() - 1), 0.5 * (cam.height() - 1));
  const auto ground = pixel_to_ground(cam, body * setup_.body_T_camera, centre);
  if (!ground) return Eigen::Vector2d::Zero();
  auto seen_at = [&](double s) {
    const Eigen::Isometry3d moved =
        body * planar_motion(s * frame.forward_speed_m_s * half, s * frame.lateral_speed_m_s * half,
                             s * frame.yaw_rate_rad_s * half);
    return ground_to_pixel(cam, moved * setup_.body_T_camera, *ground);
  };
  const auto a = seen_at(-1), b = seen_at(1);
  if (!a || !b) return Eigen::Vector2d::Zero();
  return *b - *a;
}

namespace {

// One image row of rays to ground offsets from the camera (metres), for the texture batch.
struct RayRow {
  const float* nx;
  const float* ny;
  int w;
  float* dx;
  float* dy;
  float* sky;  // projective path: > 0 marks sky, 1 + sine of the elevation
};

// a = t * (r00 r01 r02 r10 r11 r12): straight-down camera, ground = affine in the ray.
[[gnu::always_inline]] inline void affine_rays_body(const RayRow& row, const float* a) {
  const float* __restrict nx = row.nx;
  const float* __restrict ny = row.ny;
  float* __restrict dx = row.dx;
  float* __restrict dy = row.dy;
  const float a00 = a[0], a01 = a[1], b0 = a[2], a10 = a[3], a11 = a[4], b1 = a[5];
  for (int x = 0; x < row.w; ++x) {
    dx[x] = a00 * nx[x] + a01 * ny[x] + b0;
    dy[x] = a10 * nx[x] + a11 * ny[x] + b1;
  }
}

// m = rotation (row major) and camera height: ray / plane intersection; returns whether the row
// has sky (rays not hitting the ground within kMaxRangeM).
[[gnu::always_inline]] inline bool projective_rays_body(const RayRow& row, const float* m) {
  const float* __restrict nx = row.nx;
  const float* __restrict ny = row.ny;
  float* __restrict dx = row.dx;
  float* __restrict dy = row.dy;
  const float r00 = m[0], r01 = m[1], r02 = m[2], r10 = m[3], r11 = m[4], r12 = m[5];
  const float r20 = m[6], r21 = m[7], r22 = m[8], cz = m[9];
  int sky_count = 0;
  for (int x = 0; x < row.w; ++x) {
    const float dxw = r00 * nx[x] + r01 * ny[x] + r02;
    const float dyw = r10 * nx[x] + r11 * ny[x] + r12;
    const float dzw = r20 * nx[x] + r21 * ny[x] + r22;
    const float q = -cz / dzw;
    // Bitwise, not short-circuit: no branch, so the loop vectorizes.
    const int sky =
        static_cast<int>(!(dzw < -1e-6f)) | static_cast<int>(q > static_cast<float>(kMaxRangeM));
    const float t = sky ? 0.0f : q;
    dx[x] = t * dxw;
    dy[x] = t * dyw;
    sky_count += sky;
  }
  if (sky_count == 0) return false;
  for (int x = 0; x < row.w; ++x) {
    const float dxw = r00 * nx[x] + r01 * ny[x] + r02;
    const float dyw = r10 * nx[x] + r11 * ny[x] + r12;
    const float dzw = r20 * nx[x] + r21 * ny[x] + r22;
    const bool sky = !(dzw < -1e-6f) || -cz / dzw > static_cast<float>(kMaxRangeM);
    row.sky[x] =
        sky ? std::clamp(dzw / std::sqrt(dxw * dxw + dyw * dyw + dzw * dzw), 0.0f, 1.0f) + 1.0f
            : 0.0f;
  }
  return true;
}

void affine_rays_scalar(const RayRow& row, const float* a) { affine_rays_body(row, a); }
bool projective_rays_scalar(const RayRow& row, const float* m) {
  return projective_rays_body(row, m);
}
#if FURROW_SIM_HAVE_AVX2_KERNELS
FURROW_SIM_AVX2 void affine_rays_avx2(const RayRow& row, const float* a) {
  affine_rays_body(row, a);
}
FURROW_SIM_AVX2 bool projective_rays_avx2(const RayRow& row, const float* m) {
  return projective_rays_body(row, m);
}
#else
void affine_rays_avx2(const RayRow& row, const float* a) { affine_rays_body(row, a); }
bool projective_rays_avx2(const RayRow& row, const float* m) {
  return projective_rays_body(row, m);
}
#endif

}  // namespace

void GroundCameraRenderer::render_albedo(const std::vector<Eigen::Isometry3d>& rows,
                                         float* albedo, int stride) {
  const CameraModel& cam = setup_.camera;
  const int w = cam.width(), h = cam.height();
  const bool per_row = rows.size() > 1;
  const Eigen::Isometry3d& mid = rows[per_row ? rows.size() / 2 : 0];
  Eigen::Matrix3d r = mid.linear();
  Eigen::Vector3d c = mid.translation();
  // A camera whose optical axis is exactly vertical maps rays to the ground affinely.
  auto vertical = [](const Eigen::Matrix3d& rr, const Eigen::Vector3d& cc) {
    return std::abs(rr(2, 0)) < 1e-12 && std::abs(rr(2, 1)) < 1e-12 && rr(2, 2) < 0 && cc.z() > 0;
  };
  bool affine = vertical(r, c);

  // Ground footprint of one pixel along the image axes (Jacobian of the ray/plane map).
  auto footprint_at = [&](double nx, double ny, bool* sky) {
    const Eigen::Vector3d d = r * Eigen::Vector3d(nx, ny, 1);
    *sky = !(d.z() < -1e-9) || -c.z() / d.z() * d.norm() > kMaxRangeM;
    if (*sky) return 0.0;
    const double t = -c.z() / d.z();
    const Eigen::Vector3d ju = t * (r.col(0) - d * (r(2, 0) / d.z())) / cam.fx();
    const Eigen::Vector3d jv = t * (r.col(1) - d * (r(2, 1) / d.z())) / cam.fy();
    return std::max(ju.head<2>().norm(), jv.head<2>().norm());
  };
  // One mip level for the whole frame when the footprint hardly varies (down-looking cameras).
  double fp_min = 1e18, fp_max = 0;
  bool any_sky = false;
  for (int k = 0; k < 9; ++k) {
    const int px = (k % 3) * (w - 1) / 2, py = (k / 3) * (h - 1) / 2;
    bool sky = false;
    const size_t i = static_cast<size_t>(py) * w + px;
    const double fp = footprint_at(ray_x_[i], ray_y_[i], &sky);
    any_sky |= sky;
    if (!sky) {
      fp_min = std::min(fp_min, fp);
      fp_max = std::max(fp_max, fp);
    }
  }
  const bool constant_fp = !any_sky && fp_max < 1.3 * fp_min;

  GroundBatch batch;
  batch.origin = c.head<2>();
  batch.dx = row_dx_.data();
  batch.dy = row_dy_.data();
  batch.count = w;
  batch.footprint = constant_fp ? nullptr : row_fp_.data();
  batch.constant_footprint = static_cast<float>(fp_max);
  batch.smooth_row = true;
  float r00, r01, r02, r10, r11, r12, r20, r21, r22, cz;
  auto set_pose = [&](const Eigen::Isometry3d& pose) {
    r = pose.linear();
    c = pose.translation();
    r00 = static_cast<float>(r(0, 0)), r01 = static_cast<float>(r(0, 1)),
    r02 = static_cast<float>(r(0, 2));
    r10 = static_cast<float>(r(1, 0)), r11 = static_cast<float>(r(1, 1)),
    r12 = static_cast<float>(r(1, 2));
    r20 = static_cast<float>(r(2, 0)), r21 = static_cast<float>(r(2, 1)),
    r22 = static_cast<float>(r(2, 2));
    cz = static_cast<float>(c.z());
    batch.origin = c.head<2>();
  };
  set_pose(mid);
  float* dxr = row_dx_.data();
  float* dyr = row_dy_.data();
  const bool use_simd = detail::simd_enabled();
  const bool offsets = !off_x_.empty();
  auto add_offsets = [&](int y) {
    // Node offsets interpolated down the grid column, then along the row.
    const int j = y / kGridStep;
    const float fy = static_cast<float>(y % kGridStep) / kGridStep;
    const float* a = off_x_.data() + static_cast<size_t>(j) * grid_w_;
    const float* b = off_y_.data() + static_cast<size_t>(j) * grid_w_;
    for (int i = 0; i < grid_w_; ++i) {
      row_off_x_[i] = a[i] + fy * (a[i + grid_w_] - a[i]);
      row_off_y_[i] = b[i] + fy * (b[i + grid_w_] - b[i]);
    }
    for (int x0 = 0, i = 0; x0 < w; x0 += kGridStep, ++i) {
      const float ax = row_off_x_[i], sx = (row_off_x_[i + 1] - ax) / kGridStep;
      const float ay = row_off_y_[i], sy = (row_off_y_[i + 1] - ay) / kGridStep;
      const int n = std::min(kGridStep, w - x0);
      float* __restrict ox = dxr + x0;
      float* __restrict oy = dyr + x0;
      for (int k = 0; k < n; ++k) {
        ox[k] += ax + static_cast<float>(k) * sx;
        oy[k] += ay + static_cast<float>(k) * sy;
      }
    }
  };
  for (int y = 0; y < h; ++y) {
    if (per_row) {
      set_pose(rows[y]);
      affine = vertical(r, c);
    }
    const float* nx = ray_x_.data() + static_cast<size_t>(y) * w;
    const float* ny = ray_y_.data() + static_cast<size_t>(y) * w;
    RayRow row{nx, ny, w, dxr, dyr, row_sky_.data()};
    if (affine) {
      const float t = static_cast<float>(-c.z() / r(2, 2));
      const float a[6] = {t * r00, t * r01, t * r02, t * r10, t * r11, t * r12};
      if (use_simd) {
        affine_rays_avx2(row, a);
      } else {
        affine_rays_scalar(row, a);
      }
      if (offsets) add_offsets(y);
      texture_->sample(batch, albedo + static_cast<size_t>(y) * stride);
      continue;
    }
    const float m[10] = {r00, r01, r02, r10, r11, r12, r20, r21, r22, cz};
    const bool row_has_sky =
        use_simd ? projective_rays_avx2(row, m) : projective_rays_scalar(row, m);
    if (offsets) add_offsets(y);
    if (!constant_fp) {
      for (int x = 0; x < w; ++x) {
        bool sky = false;
        const double fp = footprint_at(nx[x], ny[x], &sky);
        row_fp_[x] = sky ? 1e3f : static_cast<float>(fp);
      }
    }
    float* out = albedo + static_cast<size_t>(y) * stride;
    texture_->sample(batch, out);
    if (row_has_sky) {
      for (int x = 0; x < w; ++x) {
        // Sky: brighter towards the horizon.
        if (row_sky_[x] > 0) out[x] = static_cast<float>(realism_.sky_albedo * (1.0 - 0.2 * (row_sky_[x] - 1.0f)));
      }
    }
  }
}

void GroundCameraRenderer::ground_offsets(const FrameState& frame,
                                          const std::vector<Eigen::Isometry3d>& rows) {
  const RealismParams& p = realism_;
  const bool relief = terrain_ && terrain_->has_relief();
  const bool sway = p.grass_sway_m > 0;
  if (!relief && !sway) {
    off_x_.clear();
    off_y_.clear();
    return;
  }
  const int h = setup_.camera.height();
  off_x_.assign(static_cast<size_t>(grid_w_) * grid_h_, 0.0f);
  off_y_.assign(off_x_.size(), 0.0f);
  row_off_x_.resize(grid_w_);
  row_off_y_.resize(grid_w_);
  const std::uint64_t sx = hash64(seed_, 0x9a55), sy = hash64(seed_, 0x9a56);
  const double inv_size = 1.0 / std::max(1e-3, p.grass_sway_size_m);
  for (int j = 0; j < grid_h_; ++j) {
    const int y = std::min(j * kGridStep, h - 1);
    const Eigen::Isometry3d& pose = rows.size() > 1 ? rows[y] : rows[0];
    const Eigen::Matrix3d r = pose.linear();
    const Eigen::Vector3d c = pose.translation();
    const double t_row = frame.time_s + (rows.size() > 1 ? (y + 0.5 - 0.5 * h) * p.readout_time_s / h : 0.0);
    for (int i = 0; i < grid_w_; ++i) {
      const size_t n = static_cast<size_t>(j) * grid_w_ + i;
      const Eigen::Vector3d d = r * Eigen::Vector3d(node_ray_x_[n], node_ray_y_[n], 1);
      if (!(d.z() < -1e-9)) continue;
      const double t0 = -c.z() / d.z();
      if (t0 * d.norm() > kMaxRangeM) continue;
      Eigen::Vector2d p0 = c.head<2>() + t0 * d.head<2>(), q = p0;
      if (relief) {
        // Fixed-point ray / surface intersection: converges while the relief's slope times the
        // ray's tangent from the vertical stays below 1 (a downward camera: always). Towards
        // the horizon (a tilted camera's upper rows) it may not: stop at the first step that
        // grows, which keeps the surface lifted by its height where the ray met the plane.
        double last_step = 1e18;
        for (int it = 0; it < 3; ++it) {
          const double t = (terrain_->height(q.x(), q.y()) - c.z()) / d.z();
          const Eigen::Vector2d next = c.head<2>() + t * d.head<2>();
          const double step = (next - q).norm();
          if (it > 0 && step >= last_step) break;
          last_step = step;
          q = next;
        }
      }
      if (sway) {
        // Gusts travel over the grass as waves (Taylor's frozen pattern advected at
        // grass_sway_hz patches per second).
        const double a = p.grass_sway_hz * t_row;
        q.x() += p.grass_sway_m * detail::gradient_noise(p0.x() * inv_size + a, p0.y() * inv_size, sx);
        q.y() += p.grass_sway_m * detail::gradient_noise(p0.x() * inv_size, p0.y() * inv_size + a, sy);
      }
      off_x_[n] = static_cast<float>(q.x() - p0.x());
      off_y_[n] = static_cast<float>(q.y() - p0.y());
    }
  }
}

GroundCameraRenderer::BlurPlan GroundCameraRenderer::blur_plan(const Eigen::Vector2d& blur) const {
  // Box of the blur length along the dominant axis (exact sub-pixel end weights); the minor axis
  // follows by linear interpolation, so every tap is a whole-row operation.
  BlurPlan plan;
  plan.vertical = std::abs(blur.y()) >= std::abs(blur.x());
  const double major = plan.vertical ? std::abs(blur.y()) : std::abs(blur.x());
  const double slope = plan.vertical ? blur.x() / blur.y() : blur.y() / blur.x();
  const int reach = static_cast<int>(std::ceil(0.5 * major - 0.5));
  double total = 0;
  for (int j = -reach; j <= reach; ++j) {
    const double lo = std::max(j - 0.5, -0.5 * major), hi = std::min(j + 0.5, 0.5 * major);
    if (hi <= lo) continue;
    const double s = j * slope;
    const double fs = std::floor(s);
    plan.taps.push_back(
        {j, static_cast<int>(fs), static_cast<float>(hi - lo), static_cast<float>(s - fs)});
    total += hi - lo;
  }
  for (BlurTap& t : plan.taps) t.weight = static_cast<float>(t.weight / total);
  return plan;
}

void GroundCameraRenderer::illumination_grid(const FrameState& frame,
                                             const Eigen::Isometry3d& world_T_camera) {
  const RealismParams& p = realism_;
  const Eigen::Matrix3d r = world_T_camera.linear();
  const Eigen::Vector3d c = world_T_camera.translation();
  // Slow auto-exposure drift.
  double gain = 1.0 + p.gain_drift * detail::gradient_noise(
                                         frame.time_s / std::max(1e-6, p.gain_drift_time_s),
                                         0.37, hash64(seed_, 0x6a1));
  if (frame.exposure_gain != 1.0) gain *= frame.exposure_gain;
  // Shadow of the vehicle box on the ground, cast along the sun direction.
  const Eigen::Vector3d sun(std::cos(p.sun_elevation_rad) * std::cos(p.sun_azimuth_rad),
                            std::cos(p.sun_elevation_rad) * std::sin(p.sun_azimuth_rad),
                            std::sin(p.sun_elevation_rad));
  const Eigen::Isometry3d body = perturbed(frame.world_T_body, frame.perturbation);
  Polygon shadow;
  double mean_height = 0;
  if (p.shadow_strength > 0 && sun.z() > 0.02) {
    Polygon corners;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d b((k & 1) ? p.shadow_box_max.x() : p.shadow_box_min.x(),
                              (k & 2) ? p.shadow_box_max.y() : p.shadow_box_min.y(),
                              (k & 4) ? p.shadow_box_max.z() : p.shadow_box_min.z());
      const Eigen::Vector3d wpt = body * b;
      corners.push_back(wpt.head<2>() - sun.head<2>() * (wpt.z() / sun.z()));
      mean_height += wpt.z() / 8;
    }
    shadow = convex_hull(corners);
  }
  const double penumbra = std::max(1e-3, kSunDiameterRad * mean_height / std::max(0.05, sun.z()));
  // Cloud shadows drift with the wind; thresholded fractal noise gives their cover.
  const double wind_angle = 2 * M_PI * hash_unit(hash64(seed_, 0x3171d));
  const Eigen::Vector2d wind = p.cloud_speed_m_s * Eigen::Vector2d(std::cos(wind_angle), std::sin(wind_angle));
  const double threshold = 0.28 * inverse_normal_cdf(std::clamp(1.0 - p.cloud_cover, 1e-4, 1 - 1e-4));
  const std::uint64_t cloud_seed = hash64(seed_, 0xc10d5);
  auto cloudiness = [&](const Eigen::Vector2d& g) {
    if (p.cloud_cover <= 0) return 0.0;
    const Eigen::Vector2d q = (g - wind * frame.time_s) / std::max(1e-3, p.cloud_size_m);
    return smoothstep(threshold - 0.12, threshold + 0.12, detail::fractal_noise(q.x(), q.y(), cloud_seed, 3));
  };
  const int cw = (grid_w_ - 1) / kCloudEvery + 2, ch = (grid_h_ - 1) / kCloudEvery + 2;
  std::vector<double> clouds(static_cast<size_t>(cw) * ch, 0.0);
  auto ground_of = [&](double nx, double ny, Eigen::Vector2d* g) {
    const Eigen::Vector3d d = r * Eigen::Vector3d(nx, ny, 1);
    if (!(d.z() < -1e-9)) return false;
    const double t = -c.z() / d.z();
    *g = c.head<2>() + t * d.head<2>();
    return true;
  };
  for (int j = 0; j < ch; ++j) {
    for (int i = 0; i < cw; ++i) {
      Eigen::Vector2d g;
      const size_t k = static_cast<size_t>(j) * cw + i;
      clouds[k] = ground_of(cloud_ray_x_[k], cloud_ray_y_[k], &g) ? cloudiness(g) : cloudiness(c.head<2>());
    }
  }
  for (int j = 0; j < grid_h_; ++j) {
    for (int i = 0; i < grid_w_; ++i) {
      const size_t n = static_cast<size_t>(j) * grid_w_ + i;
      const int ci = i / kCloudEvery, cj = j / kCloudEvery;
      const double fi = double(i % kCloudEvery) / kCloudEvery, fj = double(j % kCloudEvery) / kCloudEvery;
      const double cl = (1 - fj) * ((1 - fi) * clouds[cj * cw + ci] + fi * clouds[cj * cw + ci + 1]) +
                        fj * ((1 - fi) * clouds[(cj + 1) * cw + ci] + fi * clouds[(cj + 1) * cw + ci + 1]);
      double direct = 1.0 - p.cloud_opacity * cl;
      Eigen::Vector2d g;
      double illum = 1.0;  // sky pixels: the sky's own brightness
      if (ground_of(node_ray_x_[n], node_ray_y_[n], &g)) {
        if (!shadow.empty()) {
          const double cover = std::clamp(0.5 - signed_distance(shadow, g) / penumbra, 0.0, 1.0);
          direct *= 1.0 - p.shadow_strength * cover;
        }
        illum = p.ambient_fraction + (1.0 - p.ambient_fraction) * direct;
      }
      gain_grid_[n] = static_cast<float>(p.white_level_dn * gain * illum * vignette_[n]);
    }
  }
}

namespace {

inline int clampi(int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); }

// The per-row work after the albedo: motion blur, gain interpolation, noise, quantization. The
// bodies are always inlined into a baseline and an AVX2 wrapper, so the compiler vectorizes each
// for its instruction set; the arithmetic (no FMA, same order) and so the bytes are the same.
struct RowContext {
  int w = 0, h = 0;
  const float* albedo = nullptr;  // pixel (0, 0); rows `stride` apart, edge-replicated margins
  int stride = 0;
  const GroundCameraRenderer::BlurTap* taps = nullptr;  // null: no blur
  int tap_count = 0;
  bool vertical = true;
  const float* gain_grid = nullptr;
  int grid_w = 0;
  const float* gauss = nullptr;
  std::uint64_t state = 0;
  float read2 = 0, inv_conv = 0;
  float* row_gain = nullptr;
  float* pixel_gain = nullptr;
  float* noise = nullptr;
  std::uint64_t* words = nullptr;  // (w + 4) / 5 noise words
  float* blurred = nullptr;
  cv::Mat* out = nullptr;
};

[[gnu::always_inline]] inline void blur_row(const RowContext& c, int y, float* __restrict o) {
  const int w = c.w, h = c.h;
  // o = ((0 + tap 0) + tap 1) + ...; the first tap is stored directly (0 + v == v: taps are sums
  // of non-negative products, never -0).
  for (int k = 0; k < c.tap_count; ++k) {
    const GroundCameraRenderer::BlurTap& t = c.taps[k];
    const float a = t.weight * (1 - t.frac), b = t.weight * t.frac;
    const bool first = k == 0;
    if (c.vertical) {
      // o[x] += a * src[x + m] + b * src[x + m + 1], indices clamped to the row.
      const float* __restrict src =
          c.albedo + static_cast<size_t>(clampi(y + t.major_offset, 0, h - 1)) * c.stride;
      const int m = t.minor_offset;
      const int x0 = clampi(-m, 0, w), x1 = std::max(x0, clampi(w - 1 - m, 0, w));
      auto edge = [&](int x) {
        return a * src[clampi(x + m, 0, w - 1)] + b * src[clampi(x + m + 1, 0, w - 1)];
      };
      if (first) {
        for (int x = 0; x < x0; ++x) o[x] = edge(x);
        for (int x = x0; x < x1; ++x) o[x] = a * src[x + m] + b * src[x + m + 1];
        for (int x = x1; x < w; ++x) o[x] = edge(x);
      } else {
        for (int x = 0; x < x0; ++x) o[x] += edge(x);
        for (int x = x0; x < x1; ++x) o[x] += a * src[x + m] + b * src[x + m + 1];
        for (int x = x1; x < w; ++x) o[x] += edge(x);
      }
    } else {
      const float* __restrict r0 =
          c.albedo + static_cast<size_t>(clampi(y + t.minor_offset, 0, h - 1)) * c.stride;
      const float* __restrict r1 =
          c.albedo + static_cast<size_t>(clampi(y + t.minor_offset + 1, 0, h - 1)) * c.stride;
      const int m = t.major_offset;
      const int x0 = clampi(-m, 0, w), x1 = clampi(w - m, 0, w);
      const float left = a * r0[0] + b * r1[0], right = a * r0[w - 1] + b * r1[w - 1];
      if (first) {
        for (int x = 0; x < x0; ++x) o[x] = left;
        for (int x = x0; x < x1; ++x) o[x] = a * r0[x + m] + b * r1[x + m];
        for (int x = x1; x < w; ++x) o[x] = right;
      } else {
        for (int x = 0; x < x0; ++x) o[x] += left;
        for (int x = x0; x < x1; ++x) o[x] += a * r0[x + m] + b * r1[x + m];
        for (int x = x1; x < w; ++x) o[x] += right;
      }
    }
  }
}

// xorshift64* words of one row: the noise depends only on (seed, frame index). Five 12-bit draws
// per word (pixel x uses bits 12 (x % 5) of word x / 5); the rest of the last word is unused.
[[gnu::always_inline]] inline std::uint64_t noise_words(std::uint64_t state, int count,
                                                        std::uint64_t* __restrict words) {
  for (int j = 0; j < count; ++j) {
    state ^= state >> 12;
    state ^= state << 25;
    state ^= state >> 27;
    words[j] = state * 0x2545F4914F6CDD1DULL;
  }
  return state;
}

// Table lookups, unrolled per word (the words are the only sequential part). No vector gathers:
// on the CPUs measured vpgatherdd/vpgatherdq were slower than scalar loads.
inline void noise_row(const std::uint64_t* words, const float* gauss, int w, float* z) {
  constexpr std::uint64_t kMask = (1u << kGaussBits) - 1;
  int x = 0, j = 0;
  for (; x + 5 <= w; x += 5, ++j) {
    const std::uint64_t bits = words[j];
    z[x] = gauss[bits & kMask];
    z[x + 1] = gauss[(bits >> kGaussBits) & kMask];
    z[x + 2] = gauss[(bits >> (2 * kGaussBits)) & kMask];
    z[x + 3] = gauss[(bits >> (3 * kGaussBits)) & kMask];
    z[x + 4] = gauss[(bits >> (4 * kGaussBits)) & kMask];
  }
  for (int k = 0; x < w; ++x, ++k) z[x] = gauss[(words[j] >> (kGaussBits * k)) & kMask];
}

// Signal s = albedo x gain; noise std sqrt(read^2 + s / conversion gain); clamp, round to 8 bit.
inline void expose_row_scalar(const float* a, const float* gain, const float* z, int begin, int end,
                              float read2, float inv_conv, std::uint8_t* o) {
  for (int x = begin; x < end; ++x) {
    const float s = a[x] * gain[x];
    const float sigma = std::sqrt(read2 + std::max(s, 0.0f) * inv_conv);
    const float v = std::min(std::max(s + sigma * z[x], 0.0f), 255.0f);
    o[x] = static_cast<std::uint8_t>(static_cast<int>(v + 0.5f));
  }
}

// Illumination x gain x vignetting for row y: bilinear in the coarse grid.
[[gnu::always_inline]] inline void row_gain_of(const RowContext& c, int y) {
  float* __restrict row_gain = c.row_gain;
  const int j = y / kGridStep;
  const float fy = static_cast<float>(y % kGridStep) / kGridStep;
  const float* __restrict g0 = c.gain_grid + static_cast<size_t>(j) * c.grid_w;
  const float* __restrict g1 = g0 + c.grid_w;
  for (int i = 0; i < c.grid_w; ++i) row_gain[i] = g0[i] + fy * (g1[i] - g0[i]);
}

[[gnu::always_inline]] inline void pixel_gain_row(const RowContext& c, int y,
                                                  float* __restrict pixel_gain) {
  const int w = c.w;
  row_gain_of(c, y);
  const float* __restrict row_gain = c.row_gain;
  float fx[kGridStep];
  for (int t = 0; t < kGridStep; ++t) fx[t] = static_cast<float>(t) / kGridStep;
  int x0 = 0;
  for (; x0 + kGridStep <= w; x0 += kGridStep) {
    const int i = x0 / kGridStep;
    const float r0 = row_gain[i], dr = row_gain[i + 1] - row_gain[i];
    for (int t = 0; t < kGridStep; ++t) pixel_gain[x0 + t] = r0 + fx[t] * dr;
  }
  for (int x = x0; x < w; ++x) {
    const int i = x / kGridStep;
    pixel_gain[x] = row_gain[i] + fx[x % kGridStep] * (row_gain[i + 1] - row_gain[i]);
  }
}

// Reference version: one pass per step and row.
void finish_rows_scalar(RowContext& c) {
  const int w = c.w;
  std::uint64_t state = c.state;
  for (int y = 0; y < c.h; ++y) {
    const float* a = c.albedo + static_cast<size_t>(y) * c.stride;
    if (c.taps) {
      blur_row(c, y, c.blurred);
      a = c.blurred;
    }
    pixel_gain_row(c, y, c.pixel_gain);
    // Sensor noise draws from the inverse-CDF table.
    state = noise_words(state, (w + 4) / 5, c.words);
    noise_row(c.words, c.gauss, w, c.noise);
    expose_row_scalar(a, c.pixel_gain, c.noise, 0, w, c.read2, c.inv_conv,
                      c.out->ptr<std::uint8_t>(y));
  }
  c.state = state;
}

#if FURROW_SIM_HAVE_AVX2_KERNELS
// Blur tap k as whole-row operands: value = a * p[x + p_off] + b * q[x + q_off], indices clamped
// to [0, w - 1].
struct RowTap {
  const float* p;
  const float* q;
  int p_off, q_off;
  float a, b;
};

// r0 + fx * (r1 - r0) for the eight pixels from x (a multiple of 8) in grid cell x / 16.
FURROW_SIM_AVX2 inline __m256 gain8_at(const float* row_gain, int x, __m256 fx_lo, __m256 fx_hi) {
  const int i = x / kGridStep;
  const float r0 = row_gain[i], dr = row_gain[i + 1] - row_gain[i];
  return _mm256_add_ps(_mm256_set1_ps(r0),
                       _mm256_mul_ps(x % kGridStep == 0 ? fx_lo : fx_hi, _mm256_set1_ps(dr)));
}

// Blurred pixel x with clamped indices, taps summed in order.
inline float blur_clamped(const RowTap* taps, int count, int x, int w) {
  float sum = 0;
  for (int k = 0; k < count; ++k) {
    const RowTap& t = taps[k];
    const float tv =
        t.a * t.p[clampi(x + t.p_off, 0, w - 1)] + t.b * t.q[clampi(x + t.q_off, 0, w - 1)];
    sum = k == 0 ? tv : sum + tv;
  }
  return sum;
}

// Eight pixels of shot + read noise and quantization, as expose_row_scalar: max_ps(0, v) is
// std::max(v, 0) and min_ps(255, v) std::min(v, 255), NaN and signed zeros included; sqrt is
// correctly rounded in both.
FURROW_SIM_AVX2 inline void expose8(__m256 albedo, __m256 gain, const float* z, float read2,
                                    float inv_conv, std::uint8_t* o) {
  const __m256 zero = _mm256_setzero_ps();
  const __m256 s = _mm256_mul_ps(albedo, gain);
  const __m256 sigma = _mm256_sqrt_ps(_mm256_add_ps(
      _mm256_set1_ps(read2), _mm256_mul_ps(_mm256_max_ps(zero, s), _mm256_set1_ps(inv_conv))));
  __m256 v = _mm256_add_ps(s, _mm256_mul_ps(sigma, _mm256_loadu_ps(z)));
  v = _mm256_min_ps(_mm256_set1_ps(255.0f), _mm256_max_ps(zero, v));
  const __m256i q = _mm256_cvttps_epi32(_mm256_add_ps(v, _mm256_set1_ps(0.5f)));
  const __m128i q16 = _mm_packus_epi32(_mm256_castsi256_si128(q), _mm256_extracti128_si256(q, 1));
  _mm_storel_epi64(reinterpret_cast<__m128i*>(o), _mm_packus_epi16(q16, q16));
}

// One pass per row over 40-pixel groups (8 noise words): the next row's xorshift words (a serial
// chain) are computed between independent vector work, blur taps accumulate in registers. Same
// operations in the same order as finish_rows_scalar, so the same bytes.
FURROW_SIM_AVX2 void finish_rows_avx2(RowContext& c) {
  constexpr int kGroup = 40;
  constexpr std::uint64_t kMask = (1u << kGaussBits) - 1;
  const int w = c.w, h = c.h;
  const int words_per_row = (w + 4) / 5;
  std::uint64_t* cur = c.words;
  std::uint64_t* next = c.words + words_per_row;
  std::uint64_t state = noise_words(c.state, words_per_row, cur);
  const float* gauss = c.gauss;
  std::vector<RowTap> taps(static_cast<size_t>(c.tap_count));
  for (int k = 0; k < c.tap_count; ++k) {
    const GroundCameraRenderer::BlurTap& t = c.taps[k];
    RowTap& r = taps[k];
    r.a = t.weight * (1 - t.frac);
    r.b = t.weight * t.frac;
    r.p_off = c.vertical ? t.minor_offset : t.major_offset;
    r.q_off = c.vertical ? t.minor_offset + 1 : t.major_offset;
  }
  static_assert(kGridStep == 16, "gain8_at takes a grid cell as two vectors");
  const __m256 fx_lo = _mm256_setr_ps(0 / 16.0f, 1 / 16.0f, 2 / 16.0f, 3 / 16.0f, 4 / 16.0f,
                                      5 / 16.0f, 6 / 16.0f, 7 / 16.0f);
  const __m256 fx_hi = _mm256_setr_ps(8 / 16.0f, 9 / 16.0f, 10 / 16.0f, 11 / 16.0f, 12 / 16.0f,
                                      13 / 16.0f, 14 / 16.0f, 15 / 16.0f);
  alignas(32) float z[kGroup];
  for (int y = 0; y < h; ++y) {
    const float* row = c.albedo + static_cast<size_t>(y) * c.stride;
    for (int k = 0; k < c.tap_count; ++k) {
      const GroundCameraRenderer::BlurTap& t = c.taps[k];
      if (c.vertical) {
        taps[k].p = taps[k].q =
            c.albedo + static_cast<size_t>(clampi(y + t.major_offset, 0, h - 1)) * c.stride;
      } else {
        taps[k].p = c.albedo + static_cast<size_t>(clampi(y + t.minor_offset, 0, h - 1)) * c.stride;
        taps[k].q =
            c.albedo + static_cast<size_t>(clampi(y + t.minor_offset + 1, 0, h - 1)) * c.stride;
      }
    }
    row_gain_of(c, y);
    const float* row_gain = c.row_gain;
    std::uint8_t* o = c.out->ptr<std::uint8_t>(y);
    const bool more_rows = y + 1 < h;
    int jn = 0;  // next-row words done
    int x0 = 0;
    for (; x0 + kGroup <= w; x0 += kGroup) {
      if (more_rows) {
        for (int i = 0; i < 8; ++i) {
          state ^= state >> 12;
          state ^= state << 25;
          state ^= state >> 27;
          next[jn + i] = state * 0x2545F4914F6CDD1DULL;
        }
        jn += 8;
      }
      for (int i = 0; i < 8; ++i) {
        const std::uint64_t bits = cur[x0 / 5 + i];
        float* zz = z + 5 * i;
        zz[0] = gauss[bits & kMask];
        zz[1] = gauss[(bits >> kGaussBits) & kMask];
        zz[2] = gauss[(bits >> (2 * kGaussBits)) & kMask];
        zz[3] = gauss[(bits >> (3 * kGaussBits)) & kMask];
        zz[4] = gauss[(bits >> (4 * kGaussBits)) & kMask];
      }
      if (c.tap_count == 0) {
        for (int v = 0; v < kGroup; v += 8)
          expose8(_mm256_loadu_ps(row + x0 + v), gain8_at(row_gain, x0 + v, fx_lo, fx_hi), z + v,
                  c.read2, c.inv_conv, o + x0 + v);
        continue;
      }
      {
        // Taps outermost, five accumulators; the albedo margins stand in for clamped indices.
        // (Blur taps are whole-row operands: a * p[x + p_off] + b * q[x + q_off].)
        __m256 acc[kGroup / 8];
        {
          const float* p = taps[0].p + (x0 + taps[0].p_off);
          const float* q = taps[0].q + (x0 + taps[0].q_off);
          const __m256 a = _mm256_set1_ps(taps[0].a), b = _mm256_set1_ps(taps[0].b);
          for (int v = 0; v < kGroup / 8; ++v)
            acc[v] = _mm256_add_ps(_mm256_mul_ps(a, _mm256_loadu_ps(p + 8 * v)),
                                   _mm256_mul_ps(b, _mm256_loadu_ps(q + 8 * v)));
        }
        for (int k = 1; k < c.tap_count; ++k) {
          const float* p = taps[k].p + (x0 + taps[k].p_off);
          const float* q = taps[k].q + (x0 + taps[k].q_off);
          const __m256 a = _mm256_set1_ps(taps[k].a), b = _mm256_set1_ps(taps[k].b);
          for (int v = 0; v < kGroup / 8; ++v)
            acc[v] =
                _mm256_add_ps(acc[v], _mm256_add_ps(_mm256_mul_ps(a, _mm256_loadu_ps(p + 8 * v)),
                                                    _mm256_mul_ps(b, _mm256_loadu_ps(q + 8 * v))));
        }
        for (int v = 0; v < kGroup / 8; ++v)
          expose8(acc[v], gain8_at(row_gain, x0 + 8 * v, fx_lo, fx_hi), z + 8 * v, c.read2,
                  c.inv_conv, o + x0 + 8 * v);
        continue;
      }
    }
    // The rest of the row (w not a multiple of 40), as the reference.
    if (more_rows) state = noise_words(state, words_per_row - jn, next + jn);
    if (x0 < w) {
      pixel_gain_row(c, y, c.pixel_gain);
      const float* gain = c.pixel_gain;
      float* zr = c.noise;
      noise_row(cur, gauss, w, zr);
      const float* a = row;
      if (c.tap_count > 0) {
        float* bl = c.blurred;
        for (int x = x0; x < w; ++x) bl[x] = blur_clamped(taps.data(), c.tap_count, x, w);
        a = bl;
      }
      expose_row_scalar(a, gain, zr, x0, w, c.read2, c.inv_conv, o);
    }
    std::swap(cur, next);
  }
  c.state = state;
}
#else
void finish_rows_avx2(RowContext& c) { finish_rows_scalar(c); }
#endif

}  // namespace

void GroundCameraRenderer::finish(const FrameState& frame, const BlurPlan* blur, cv::Mat& out) {
  const int w = setup_.camera.width(), h = setup_.camera.height();
  out.create(h, w, CV_8UC1);
  RowContext c;
  c.w = w;
  c.h = h;
  c.albedo = albedo_.data() + albedo_margin_;
  c.stride = albedo_stride_;
  if (blur && !blur->taps.empty()) {
    c.taps = blur->taps.data();
    c.tap_count = static_cast<int>(blur->taps.size());
    c.vertical = blur->vertical;
  }
  c.gain_grid = gain_grid_.data();
  c.grid_w = grid_w_;
  c.gauss = gauss_.data();
  c.read2 = static_cast<float>(realism_.read_noise_dn * realism_.read_noise_dn);
  c.inv_conv = static_cast<float>(1.0 / std::max(1e-9, realism_.conversion_gain_e_per_dn));
  c.state = hash64(seed_, static_cast<std::uint64_t>(frame.index), 0x5e45) | 1;
  c.row_gain = row_gain_.data();
  c.pixel_gain = pixel_gain_.data();
  c.noise = noise_.data();
  c.words = noise_words_.data();
  c.blurred = blurred_.data();
  c.out = &out;
  if (detail::simd_enabled()) {
    finish_rows_avx2(c);
  } else {
    finish_rows_scalar(c);
  }
}

void GroundCameraRenderer::render(const FrameState& frame, cv::Mat& out) {
  const int w = setup_.camera.width(), h = setup_.camera.height();
  const Eigen::Isometry3d world_T_cam = world_T_camera(frame);
  // Camera pose of every row: one for a global shutter, else each row at its own time (the
  // body moved by the twist, perturbed by the vibration and terrain of that moment).
  const bool rolling = realism_.readout_time_s > 0;
  if (!rolling) {
    row_poses_.assign(1, frame.perturbation_at
                             ? perturbed(frame.world_T_body, frame.perturbation_at(0.0)) *
                                   setup_.body_T_camera
                             : world_T_cam);
  } else {
    row_poses_.resize(static_cast<size_t>(h));
    auto dt_of = [&](double y) { return (y + 0.5 - 0.5 * h) * realism_.readout_time_s / h; };
    // The perturbation at every kGridStep-th row, linear in between (the readout is 1 ms per 16
    // rows at VGA: even the engine's 19 Hz is smooth at that spacing).
    std::vector<PosePerturbation> knots;
    if (frame.perturbation_at) {
      for (int y = 0; y < h + kGridStep; y += kGridStep) knots.push_back(frame.perturbation_at(dt_of(y)));
    }
    for (int y = 0; y < h; ++y) {
      const double dt = dt_of(y);
      const Eigen::Isometry3d body =
          frame.world_T_body * planar_motion(frame.forward_speed_m_s * dt,
                                             frame.lateral_speed_m_s * dt, frame.yaw_rate_rad_s * dt);
      PosePerturbation pert = frame.perturbation;
      if (!knots.empty()) {
        const PosePerturbation& a = knots[y / kGridStep];
        const PosePerturbation& b = knots[y / kGridStep + 1];
        const double w = static_cast<double>(y % kGridStep) / kGridStep;
        pert.dz_m = a.dz_m + w * (b.dz_m - a.dz_m);
        pert.roll_rad = a.roll_rad + w * (b.roll_rad - a.roll_rad);
        pert.pitch_rad = a.pitch_rad + w * (b.pitch_rad - a.pitch_rad);
      }
      row_poses_[y] = perturbed(body, pert) * setup_.body_T_camera;
    }
  }
  ground_offsets(frame, row_poses_);
  const Eigen::Vector2d blur = blur_vector(frame);
  const bool blurred = blur.norm() > 0.25;
  BlurPlan plan;
  if (blurred) plan = blur_plan(blur);
  // Albedo rows with margins of edge copies as wide as the blur reaches sideways, so the blur
  // reads clamped pixels without clamping indices.
  int margin = 0;
  for (const BlurTap& t : plan.taps) {
    const int sideways = plan.vertical ? t.minor_offset : t.major_offset;
    margin = std::max({margin, std::abs(sideways), std::abs(sideways + 1)});
  }
  margin = (margin + 7) / 8 * 8;
  if (albedo_margin_ < margin || albedo_.empty()) {
    albedo_margin_ = std::max(albedo_margin_, margin);
    albedo_stride_ = w + 2 * albedo_margin_;
    albedo_.assign(static_cast<size_t>(albedo_stride_) * h, 0.0f);
  }
  float* albedo = albedo_.data() + albedo_margin_;
  render_albedo(row_poses_, albedo, albedo_stride_);
  if (blurred) {
    for (int y = 0; y < h; ++y) {
      float* row = albedo + static_cast<size_t>(y) * albedo_stride_;
      std::fill(row - albedo_margin_, row, row[0]);
      std::fill(row + w, row + w + albedo_margin_, row[w - 1]);
    }
  }
  illumination_grid(frame, world_T_cam);
  finish(frame, blurred ? &plan : nullptr, out);
}

cv::Mat GroundCameraRenderer::render(const FrameState& frame) {
  cv::Mat out;
  render(frame, out);
  return out;
}

}  // namespace furrow::sim
