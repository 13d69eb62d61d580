#include "sim/render/renderer.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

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
  albedo_.resize(ray_x_.size());
  blurred_.resize(ray_x_.size());
  gain_grid_.resize(static_cast<size_t>(grid_w_) * grid_h_);
  row_dx_.resize(w);
  row_dy_.resize(w);
  row_fp_.resize(w);
  row_sky_.resize(w);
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

void GroundCameraRenderer::render_albedo(const Eigen::Isometry3d& world_T_camera, float* albedo) {
  const CameraModel& cam = setup_.camera;
  const int w = cam.width(), h = cam.height();
  const Eigen::Matrix3d r = world_T_camera.linear();
  const Eigen::Vector3d c = world_T_camera.translation();
  // A camera whose optical axis is exactly vertical maps rays to the ground affinely.
  const bool affine = std::abs(r(2, 0)) < 1e-12 && std::abs(r(2, 1)) < 1e-12 && r(2, 2) < 0 &&
                      c.z() > 0;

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
  const float r00 = static_cast<float>(r(0, 0)), r01 = static_cast<float>(r(0, 1)),
              r02 = static_cast<float>(r(0, 2));
  const float r10 = static_cast<float>(r(1, 0)), r11 = static_cast<float>(r(1, 1)),
              r12 = static_cast<float>(r(1, 2));
  const float r20 = static_cast<float>(r(2, 0)), r21 = static_cast<float>(r(2, 1)),
              r22 = static_cast<float>(r(2, 2));
  const float cz = static_cast<float>(c.z());
  float* dxr = row_dx_.data();
  float* dyr = row_dy_.data();
  for (int y = 0; y < h; ++y) {
    const float* nx = ray_x_.data() + static_cast<size_t>(y) * w;
    const float* ny = ray_y_.data() + static_cast<size_t>(y) * w;
    if (affine) {
      const float t = static_cast<float>(-c.z() / r(2, 2));
      const float a00 = t * r00, a01 = t * r01, b0 = t * r02;
      const float a10 = t * r10, a11 = t * r11, b1 = t * r12;
      for (int x = 0; x < w; ++x) {
        dxr[x] = a00 * nx[x] + a01 * ny[x] + b0;
        dyr[x] = a10 * nx[x] + a11 * ny[x] + b1;
      }
      texture_->sample(batch, albedo + static_cast<size_t>(y) * w);
      continue;
    }
    bool row_has_sky = false;
    for (int x = 0; x < w; ++x) {
      const float dxw = r00 * nx[x] + r01 * ny[x] + r02;
      const float dyw = r10 * nx[x] + r11 * ny[x] + r12;
      const float dzw = r20 * nx[x] + r21 * ny[x] + r22;
      const bool sky = !(dzw < -1e-6f) || -cz / dzw > static_cast<float>(kMaxRangeM);
      const float t = sky ? 0.0f : -cz / dzw;
      dxr[x] = t * dxw;
      dyr[x] = t * dyw;
      row_sky_[x] = sky ? std::clamp(dzw / std::sqrt(dxw * dxw + dyw * dyw + dzw * dzw), 0.0f, 1.0f) + 1.0f : 0.0f;
      row_has_sky |= sky;
    }
    if (!constant_fp) {
      for (int x = 0; x < w; ++x) {
        bool sky = false;
        const double fp = footprint_at(nx[x], ny[x], &sky);
        row_fp_[x] = sky ? 1e3f : static_cast<float>(fp);
      }
    }
    float* out = albedo + static_cast<size_t>(y) * w;
    texture_->sample(batch, out);
    if (row_has_sky) {
      for (int x = 0; x < w; ++x) {
        // Sky: brighter towards the horizon.
        if (row_sky_[x] > 0) out[x] = static_cast<float>(realism_.sky_albedo * (1.0 - 0.2 * (row_sky_[x] - 1.0f)));
      }
    }
  }
}

void GroundCameraRenderer::motion_blur(const Eigen::Vector2d& blur, const float* in,
                                       float* out) const {
  const int w = setup_.camera.width(), h = setup_.camera.height();
  // Box of the blur length along the dominant axis (exact sub-pixel end weights); the minor axis
  // follows by linear interpolation, so every tap is a whole-row operation.
  const bool vertical = std::abs(blur.y()) >= std::abs(blur.x());
  const double major = vertical ? std::abs(blur.y()) : std::abs(blur.x());
  const double slope = vertical ? blur.x() / blur.y() : blur.y() / blur.x();
  const int reach = static_cast<int>(std::ceil(0.5 * major - 0.5));
  struct Tap {
    int major_offset, minor_offset;
    float weight, frac;
  };
  std::vector<Tap> taps;
  double total = 0;
  for (int j = -reach; j <= reach; ++j) {
    const double lo = std::max(j - 0.5, -0.5 * major), hi = std::min(j + 0.5, 0.5 * major);
    if (hi <= lo) continue;
    const double s = j * slope;
    const double fs = std::floor(s);
    taps.push_back({j, static_cast<int>(fs), static_cast<float>(hi - lo), static_cast<float>(s - fs)});
    total += hi - lo;
  }
  for (Tap& t : taps) t.weight = static_cast<float>(t.weight / total);
  auto clampi = [](int v, int lo, int hi) { return v < lo ? lo : (v > hi ? hi : v); };
  if (vertical) {
    const int pad = reach * static_cast<int>(std::ceil(std::abs(slope))) + 2;
    std::vector<float> padded(static_cast<size_t>(w) + 2 * pad);
    for (int y = 0; y < h; ++y) {
      float* o = out + static_cast<size_t>(y) * w;
      std::fill(o, o + w, 0.0f);
      for (const Tap& t : taps) {
        const float* src = in + static_cast<size_t>(clampi(y + t.major_offset, 0, h - 1)) * w;
        for (int x = 0; x < pad; ++x) {
          padded[x] = src[0];
          padded[pad + w + x] = src[w - 1];
        }
        std::copy(src, src + w, padded.begin() + pad);
        const float* p = padded.data() + pad + t.minor_offset;
        const float a = t.weight * (1 - t.frac), b = t.weight * t.frac;
        for (int x = 0; x < w; ++x) o[x] += a * p[x] + b * p[x + 1];
      }
    }
  } else {
    for (int y = 0; y < h; ++y) {
      float* o = out + static_cast<size_t>(y) * w;
      std::fill(o, o + w, 0.0f);
      for (const Tap& t : taps) {
        const float* r0 = in + static_cast<size_t>(clampi(y + t.minor_offset, 0, h - 1)) * w;
        const float* r1 = in + static_cast<size_t>(clampi(y + t.minor_offset + 1, 0, h - 1)) * w;
        const float a = t.weight * (1 - t.frac), b = t.weight * t.frac;
        const int x0 = clampi(-t.major_offset, 0, w), x1 = clampi(w - t.major_offset, 0, w);
        for (int x = 0; x < x0; ++x) o[x] += a * r0[0] + b * r1[0];
        for (int x = x0; x < x1; ++x) o[x] += a * r0[x + t.major_offset] + b * r1[x + t.major_offset];
        for (int x = x1; x < w; ++x) o[x] += a * r0[w - 1] + b * r1[w - 1];
      }
    }
  }
}

void GroundCameraRenderer::illumination_grid(const FrameState& frame,
                                             const Eigen::Isometry3d& world_T_camera) {
  const RealismParams& p = realism_;
  const Eigen::Matrix3d r = world_T_camera.linear();
  const Eigen::Vector3d c = world_T_camera.translation();
  // Slow auto-exposure drift.
  const double gain = 1.0 + p.gain_drift * detail::gradient_noise(
                                               frame.time_s / std::max(1e-6, p.gain_drift_time_s),
                                               0.37, hash64(seed_, 0x6a1));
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

void GroundCameraRenderer::expose(const FrameState& frame, const float* albedo,
                                  cv::Mat& out) const {
  const int w = setup_.camera.width(), h = setup_.camera.height();
  out.create(h, w, CV_8UC1);
  thread_local std::vector<float> row_gain, pixel_gain, z;
  row_gain.resize(grid_w_);
  pixel_gain.resize(w);
  z.resize(w);
  const float read2 = static_cast<float>(realism_.read_noise_dn * realism_.read_noise_dn);
  const float inv_conv = static_cast<float>(1.0 / std::max(1e-9, realism_.conversion_gain_e_per_dn));
  // xorshift64* seeded per frame: the noise depends only on (seed, frame index).
  std::uint64_t state = hash64(seed_, static_cast<std::uint64_t>(frame.index), 0x5e45) | 1;
  constexpr std::uint64_t kMask = (1u << kGaussBits) - 1;
  for (int y = 0; y < h; ++y) {
    const int j = y / kGridStep;
    const float fy = static_cast<float>(y % kGridStep) / kGridStep;
    const float* g0 = gain_grid_.data() + static_cast<size_t>(j) * grid_w_;
    const float* g1 = g0 + grid_w_;
    for (int i = 0; i < grid_w_; ++i) row_gain[i] = g0[i] + fy * (g1[i] - g0[i]);
    for (int x = 0; x < w; ++x) {
      const int i = x / kGridStep;
      const float fx = static_cast<float>(x % kGridStep) / kGridStep;
      pixel_gain[x] = row_gain[i] + fx * (row_gain[i + 1] - row_gain[i]);
    }
    for (int x = 0; x < w;) {
      state ^= state >> 12;
      state ^= state << 25;
      state ^= state >> 27;
      std::uint64_t bits = state * 0x2545F4914F6CDD1DULL;
      for (int k = 0; k < 5 && x < w; ++k, ++x) {
        z[x] = gauss_[bits & kMask];
        bits >>= kGaussBits;
      }
    }
    const float* a = albedo + static_cast<size_t>(y) * w;
    std::uint8_t* o = out.ptr<std::uint8_t>(y);
    // Branch-free so it vectorizes.
    for (int x = 0; x < w; ++x) {
      const float s = a[x] * pixel_gain[x];
      const float sigma = std::sqrt(read2 + std::max(s, 0.0f) * inv_conv);
      const float v = std::min(std::max(s + sigma * z[x], 0.0f), 255.0f);
      o[x] = static_cast<std::uint8_t>(static_cast<int>(v + 0.5f));
    }
  }
}

void GroundCameraRenderer::render(const FrameState& frame, cv::Mat& out) {
  const Eigen::Isometry3d world_T_cam = world_T_camera(frame);
  render_albedo(world_T_cam, albedo_.data());
  const float* src = albedo_.data();
  const Eigen::Vector2d blur = blur_vector(frame);
  if (blur.norm() > 0.25) {
    motion_blur(blur, albedo_.data(), blurred_.data());
    src = blurred_.data();
  }
  illumination_grid(frame, world_T_cam);
  expose(frame, src, out);
}

cv::Mat GroundCameraRenderer::render(const FrameState& frame) {
  cv::Mat out;
  render(frame, out);
  return out;
}

}  // namespace furrow::sim
