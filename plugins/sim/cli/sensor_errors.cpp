// SPDX-License-Identifier: Apache-2.0
#include "sensor_errors.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "furrow/calibrate/calibration.hpp"

namespace furrow::sim {

using detail::hash64;
using detail::hash_unit;

namespace {

double gauss(std::uint64_t seed, std::uint64_t stream, std::uint64_t i) {
  return normal_draw(seed, stream, i);
}

// Seed streams of the fixed draws (one per source: switching a source off leaves the others).
enum : std::uint64_t {
  kStreamRig = 0x1001,
  kStreamCalib = 0x1002,
  kStreamTape = 0x1003,
  kStreamLevel = 0x1004,
  kStreamSync = 0x1005,
  kStreamClock = 0x1006,
};

cv::Mat to_cv(const Eigen::Matrix3d& m) {
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = m(i, j);
  return r;
}

Eigen::Matrix3d small_rotation(double ax, double ay, double az) {
  return (Eigen::AngleAxisd(ay, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(ax, Eigen::Vector3d::UnitX()) *
          Eigen::AngleAxisd(az, Eigen::Vector3d::UnitZ()))
      .toRotationMatrix();
}

}  // namespace

double normal_draw(std::uint64_t seed, std::uint64_t stream, std::uint64_t i) {
  const double u1 = std::max(1e-300, hash_unit(hash64(seed, stream, i, 1)));
  const double u2 = hash_unit(hash64(seed, stream, i, 2));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
}

ErrorBudget ErrorBudget::thesis() {
  ErrorBudget b;
  b.stereo_calibration.on = true;
  b.stereo_sync.on = true;
  // VGA web camera at 30 fps: the 480 active lines of a 525-line frame are read in 480 / 525 of
  // 33.3 ms; the sensor reads the whole frame also when it delivers 320x240.
  b.rolling_shutter_readout_s = 0.030;
  b.auto_exposure.on = true;
  b.ball_occlusion.on = true;
  b.ball_highlight = true;
  b.servo.on = true;
  b.rig_level.on = true;
  b.clock.on = true;
  b.terrain.on = true;
  b.sinkage.on = true;
  b.engine_vibration.on = true;
  b.dust.on = true;
  b.grass_motion.on = true;
  b.illumination.on = true;
  b.frame_timing.on = true;
  b.camera_calibration.on = true;
  return b;
}

const std::vector<std::string>& ErrorBudget::source_names() {
  static const std::vector<std::string> names = {
      "stereo_calibration", "stereo_sync", "rolling_shutter", "auto_exposure", "ball_occlusion",
      "ball_highlight",     "servo",       "rig_level",       "clock",         "terrain",
      "sinkage",            "engine_vibration", "dust",       "grass_motion",  "illumination",
      "frame_timing",       "camera_calibration"};
  return names;
}

bool ErrorBudget::any_station_source() const {
  return stereo_calibration.on || stereo_sync.on || rolling_shutter_readout_s > 0 ||
         auto_exposure.on || ball_occlusion.on || servo.on || rig_level.on || clock.on;
}

// ---- servo -------------------------------------------------------------------------------------

HobbyServo::HobbyServo(const ServoSource& s, double initial_rad) : p_(s) {
  segments_.push_back({-1e9, initial_rad, initial_rad, 1});
  platform0_.push_back(initial_rad);
}

const HobbyServo::Segment& HobbyServo::segment_at(double t, std::size_t* index) const {
  std::size_t i = segments_.size() - 1;
  while (i > 0 && segments_[i].t0 > t) --i;
  if (index) *index = i;
  return segments_[i];
}

double HobbyServo::motor_in(const Segment& s, double t, int* dir) const {
  const double gap = s.target - s.motor0;
  const double travel = std::abs(gap) - 0.5 * p_.deadband_rad;
  if (travel <= 0 || t <= s.t0) {
    if (dir) *dir = s.dir;
    return s.motor0;
  }
  if (dir) *dir = gap > 0 ? 1 : -1;
  const double moved = std::min(p_.max_rate_rad_s * (t - s.t0), travel);
  return s.motor0 + (gap > 0 ? moved : -moved);
}

double HobbyServo::motor_at(double t) const { return motor_in(segment_at(t, nullptr), t, nullptr); }

double HobbyServo::angle_at(double t) const {
  // Play operator: the platform moves only when the motor pushes it (friction holds it
  // otherwise); within a segment the motor moves one way, so this is exact.
  std::size_t i = 0;
  const Segment& s = segment_at(t, &i);
  const double m = motor_in(s, t, nullptr);
  const double half = 0.5 * p_.backlash_rad;
  return std::clamp(platform0_[i], m - half, m + half);
}

void HobbyServo::command(double t, double target_rad) {
  int dir = 1;
  std::size_t i = 0;
  const Segment& s = segment_at(t, &i);
  const double m = motor_in(s, t, &dir);
  const double p = angle_at(t);
  segments_.push_back({t, m, target_rad, dir});
  platform0_.push_back(p);
}

// ---- clocks ------------------------------------------------------------------------------------

double CameraClock::newest_before(double t, double exposure_to_available_s) const {
  const double k = std::floor((t - exposure_to_available_s - phase_s) / period_s);
  return phase_s + k * period_s;
}

// ---- fixed draws -------------------------------------------------------------------------------

StationBuild draw_station_build(const ErrorBudget& b, const StationParams& nominal,
                                std::uint64_t seed) {
  StationBuild out;
  if (b.stereo_calibration.on) {
    const StereoCalibrationSource& s = b.stereo_calibration;
    auto camera = [&](int side) {
      const std::uint64_t k = static_cast<std::uint64_t>(side) * 16;
      StationCameraBuild c;
      c.fx = c.fy = nominal.focal_px * (1.0 + s.focal_spread * gauss(seed, kStreamRig, k + 0));
      c.cx = 0.5 * (nominal.width - 1) + s.principal_point_std_px * gauss(seed, kStreamRig, k + 1);
      c.cy = 0.5 * (nominal.height - 1) + s.principal_point_std_px * gauss(seed, kStreamRig, k + 2);
      c.distortion.k1 = s.k1 + s.k1_spread * gauss(seed, kStreamRig, k + 3);
      c.distortion.k2 = s.k2;
      c.yaw_rad = s.rotation_std_rad * gauss(seed, kStreamRig, k + 4);
      c.pitch_rad = s.rotation_std_rad * gauss(seed, kStreamRig, k + 5);
      c.roll_rad = s.rotation_std_rad * gauss(seed, kStreamRig, k + 6);
      c.offset_m = Eigen::Vector3d(s.baseline_std_m / std::sqrt(2.0) * gauss(seed, kStreamRig, k + 7),
                                   0.0005 * gauss(seed, kStreamRig, k + 8),
                                   0.0005 * gauss(seed, kStreamRig, k + 9));
      return c;
    };
    out.left = camera(0);
    out.right = camera(1);
    // The thesis aligned the two cameras so that the tag lies on the same scan line in both
    // (5.3: the correspondence fails otherwise): the right camera is tilted until the ball at
    // mid range (8 m, 0.45 m above the lenses) is on the left camera's row, to the pixel or so an
    // operator sees on a live image.
    auto row_of = [&](const StationCameraBuild& c, double x_rig) {
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(c.yaw_rad, Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(c.pitch_rad, Eigen::Vector3d::UnitX()) *
                                 Eigen::AngleAxisd(c.roll_rad, Eigen::Vector3d::UnitZ()))
                                    .toRotationMatrix();
      const Eigen::Vector3d q = r.transpose() * (Eigen::Vector3d(0, -0.45, 8.0) -
                                                 Eigen::Vector3d(x_rig, 0, 0) - c.offset_m);
      return c.cy + c.fy * q.y() / q.z();
    };
    const double half = 0.5 * nominal.baseline_m;
    const double want = row_of(*out.left, -half) + s.alignment_std_px * gauss(seed, kStreamRig, 99);
    for (int it = 0; it < 3; ++it) {
      StationCameraBuild probe = *out.right;
      probe.pitch_rad += 1e-4;
      const double v0 = row_of(*out.right, half), v1 = row_of(probe, half);
      out.right->pitch_rad += (want - v0) / ((v1 - v0) / 1e-4);
    }
  }
  if (b.rig_level.on) {
    out.rig_roll = b.rig_level.tilt_std_rad * gauss(seed, kStreamLevel, 0);
    out.rig_pitch = b.rig_level.tilt_std_rad * gauss(seed, kStreamLevel, 1);
  }
  if (b.stereo_sync.on) {
    auto clock = [&](int side) {
      CameraClock c;
      const double ppm = b.stereo_sync.clock_ppm_std * gauss(seed, kStreamSync, side);
      c.period_s = 1.0 / (b.stereo_sync.camera_fps * (1.0 + 1e-6 * ppm));
      c.phase_s = c.period_s * hash_unit(hash64(seed, kStreamSync, side, 7));
      return c;
    };
    out.left_clock = clock(0);
    out.right_clock = clock(1);
  }
  if (b.clock.on) {
    out.clock_offset_s = b.clock.offset_std_s * gauss(seed, kStreamClock, 0);
    out.clock_drift = 1e-6 * b.clock.drift_ppm_std * gauss(seed, kStreamClock, 1);
  }
  return out;
}

// ---- calibrations ------------------------------------------------------------------------------

bool write_chessboard_calibration(const ErrorBudget& b, const StereoStation& rig,
                                  std::uint64_t seed, const std::string& path, std::string* error) {
  // Source off: the calibration is perfect (and the rig ideal).
  StereoCalibrationSource s = b.stereo_calibration;
  if (!s.on) {
    s.calib_focal_std = s.calib_row_std_rad = s.calib_disparity_std_rad = 0;
    s.calib_baseline_std = 0;
  }
  const cv::Size size(rig.params().width, rig.params().height);
  // The estimate of each camera: the built one up to the calibration's errors.
  auto estimate = [&](bool right, cv::Mat& k, cv::Mat& d) {
    const CameraModel& c = rig.camera_built(right);
    const double f = 1.0 + s.calib_focal_std * gauss(seed, kStreamCalib, 0);
    k = (cv::Mat_<double>(3, 3) << c.fx() * f, 0, c.cx(), 0, c.fy() * f, c.cy(), 0, 0, 1);
    const Distortion& q = c.distortion();
    d = (cv::Mat_<double>(1, 5) << q.k1, q.k2, q.p1, q.p2, q.k3);
  };
  cv::Mat kl, dl, kr, dr;
  estimate(false, kl, dl);
  estimate(true, kr, dr);
  // right_T_left of the rig as built, up to a small rotation and a scale error of T.
  const Eigen::Isometry3d right_T_left = rig.rig_T_camera_built(true).inverse() * rig.rig_T_camera_built(false);
  // About x: rows; about y: disparity; about z: a little of both (half the row error).
  const Eigen::Matrix3d r_est =
      small_rotation(s.calib_row_std_rad * gauss(seed, kStreamCalib, 40),
                     s.calib_disparity_std_rad * gauss(seed, kStreamCalib, 41),
                     0.5 * s.calib_row_std_rad * gauss(seed, kStreamCalib, 42)) *
      right_T_left.linear();
  const Eigen::Vector3d t_est =
      right_T_left.translation() * (1.0 + s.calib_baseline_std * gauss(seed, kStreamCalib, 43));
  cv::Mat R = to_cv(r_est);
  cv::Mat T = (cv::Mat_<double>(3, 1) << t_est.x(), t_est.y(), t_est.z());
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(kl, dl, kr, dr, size, R, T, R1, R2, P1, P2, Q, cv::CALIB_ZERO_DISPARITY, 0.0,
                    size);
  // E = [T]x R, F = K_r^-T E K_l^-1 (as cv::stereoCalibrate reports them).
  cv::Mat tx = (cv::Mat_<double>(3, 3) << 0, -t_est.z(), t_est.y(), t_est.z(), 0, -t_est.x(),
                -t_est.y(), t_est.x(), 0);
  cv::Mat E = tx * R;
  cv::Mat F = kr.inv().t() * E * kl.inv();
  try {
    cv::FileStorage fs(path, cv::FileStorage::WRITE);
    if (!fs.isOpened()) {
      if (error) *error = path + ": cannot write";
      return false;
    }
    fs << "image_width" << size.width << "image_height" << size.height;
    fs << "camera_matrix_left" << kl << "distortion_coefficients_left" << dl;
    fs << "camera_matrix_right" << kr << "distortion_coefficients_right" << dr;
    fs << "R" << R << "T" << T << "E" << E << "F" << F;
    fs << "R1" << R1 << "R2" << R2 << "P1" << P1 << "P2" << P2 << "Q" << Q;
    fs << "baseline" << t_est.norm();
    fs << "simulated" << "chessboard calibration of the simulated rig (furrow sim, stereo_calibration)";
  } catch (const cv::Exception& e) {
    if (error) *error = path + ": " + e.what();
    return false;
  }
  return true;
}

std::optional<double> write_range_curve(const ErrorBudget& b, const StereoStation& rig,
                                        std::uint64_t seed, const std::string& curve_path,
                                        const std::string& points_path, std::string* error) {
  // Source off: a perfect calibration, i.e. eq. 5.12 of the ideal rig (no rounding, no tape).
  StereoCalibrationSource s = b.stereo_calibration;
  if (!s.on) {
    s.tape_std_m = 0;
    s.curve_model = "inverse";
  }
  // The rig looks along the field diagonal; the ball (on the tractor, at its mast height) is set
  // down at each taped range on the right camera's axis, as an operator centres it.
  const double pan = -M_PI / 4;
  const Eigen::Isometry3d world_T_rig = rig.world_T_rig_built(pan);
  const Eigen::Isometry3d world_T_left = world_T_rig * rig.rig_T_camera_built(false);
  const Eigen::Isometry3d world_T_right = world_T_rig * rig.rig_T_camera_built(true);
  const Eigen::Vector2d axis(std::cos(pan + M_PI / 2), std::sin(pan + M_PI / 2));
  const double ball_z = rig.ball().position_body.z();
  std::vector<calibrate::RangeSample> samples;
  std::uint64_t i = 0;
  for (double r = s.curve_min_m; r <= s.curve_max_m + 1e-9; r += s.curve_step_m, ++i) {
    const Eigen::Vector3d ball(axis.x() * r, axis.y() * r, ball_z);
    const Eigen::Vector3d pl = world_T_left.inverse() * ball, pr = world_T_right.inverse() * ball;
    if (pl.z() <= 0 || pr.z() <= 0) continue;
    const double ul = rig.camera_built(false).project(pl).x();
    const double ur = rig.camera_built(true).project(pr).x();
    // The thesis's template match returns a whole-pixel shift (no sub-pixel step in 5.3).
    calibrate::RangeSample q;
    q.disparity = b.stereo_calibration.on ? std::round(ul - ur) : ul - ur;
    // The range the operator reads off the tape (station to ball, on the ground).
    q.range = r + s.tape_std_m * gauss(seed, kStreamTape, i);
    samples.push_back(q);
  }
  const auto model = calibrate::parse_curve_model(s.curve_model);
  if (!model) {
    if (error) *error = "unknown range-curve model '" + s.curve_model + "'";
    return std::nullopt;
  }
  std::string e;
  auto curve = calibrate::fit_range_curve(samples, *model, &e);
  if (!curve) {
    if (error) *error = "range curve: " + e;
    return std::nullopt;
  }
  if (!calibrate::save_range_curve_yaml(*curve, curve_path, &e)) {
    if (error) *error = e;
    return std::nullopt;
  }
  // The measurement variance the thesis stored from its calibration ("look up the variance R_k
  // ... from its stored PDF", 6.0.6): the fit's RMS range residual, as a disparity sigma at the
  // middle of the calibrated ranges (the node scales it with the curve's slope).
  const double z_mid = 0.5 * (s.curve_min_m + s.curve_max_m);
  double d_mid = 0.5 * (curve->disparity_min + curve->disparity_max), best = 1e18;
  for (double d = curve->disparity_min; d <= curve->disparity_max; d += 0.25) {
    const auto z = curve->range(d);
    if (z && std::abs(*z - z_mid) < best) {
      best = std::abs(*z - z_mid);
      d_mid = d;
    }
  }
  const auto z1 = curve->range(d_mid + 0.5), z0 = curve->range(d_mid - 0.5);
  const double slope = z1 && z0 ? std::abs(*z1 - *z0) : 0.0;
  const double sigma_d = slope > 0 ? std::max(0.29, curve->rmse_m / slope) : 0.5;
  std::ofstream c(curve_path, std::ios::app);
  c << "sigma_disparity: " << sigma_d << "\n";
  c << "# simulated: the thesis's range calibration (5.5) of the rig as built (furrow sim)\n";
  std::ofstream pts(points_path);
  pts.precision(10);
  pts << "# furrow sim: the thesis's range calibration (5.5): disparity (px, whole pixels) of the\n"
         "# ball at each taped range (m), and the fit through them (range_curve.yaml)\n";
  pts << "r_squared: " << curve->r_squared << "\nrmse_m: " << curve->rmse_m << "\npoints:\n";
  for (const auto& q : samples) pts << "  - [" << q.disparity << ", " << q.range << "]\n";
  if (!c || !pts) {
    if (error) *error = curve_path + ": write failed";
    return std::nullopt;
  }
  return curve->r_squared;
}

}  // namespace furrow::sim
