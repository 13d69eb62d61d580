// SPDX-License-Identifier: Apache-2.0
// `furrow sim`: a scenario -> a dataset folder (docs/simulator.md, "Scenarios and furrow sim").
//
// One event loop over the union of every stream's stamps, the controller's ticks and the
// manoeuvre's switches; the vehicle model is stepped exactly to each event. With the error
// budget (sensor_errors.hpp) the loop also stops at each station camera's own exposure time, and
// the sensors are rendered as the thesis's hardware would have seen the scene; without it the
// datasets are byte for byte those of the clean simulator.
#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "io/dataset.hpp"
#include "scenario.hpp"
#include "sim/render/stereo_station.hpp"
#include "sim/render/terrain.hpp"

namespace fs = std::filesystem;

namespace furrow::sim {

namespace {

io::CameraCalibration calibration_of(const CameraModel& c) {
  io::CameraCalibration k;
  k.width = c.width();
  k.height = c.height();
  const Eigen::Matrix3d m = c.camera_matrix();
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) k.camera_matrix(r, q) = m(r, q);
  const Distortion& d = c.distortion();
  k.distortion = {d.k1, d.k2, d.p1, d.p2, d.k3};
  return k;
}

io::CameraMounting mounting_of(const Eigen::Isometry3d& body_T_camera) {
  io::CameraMounting m;
  const Eigen::Vector3d t = body_T_camera.translation();
  const Eigen::Vector3d axis = body_T_camera.linear().col(2);
  m.x = t.x();
  m.y = t.y();
  m.z = t.z();
  m.pitch_down_rad = std::asin(std::clamp(-axis.z(), -1.0, 1.0));
  const double horiz = std::hypot(axis.x(), axis.y());
  m.yaw_rad = horiz > 1e-9 ? std::atan2(axis.y(), axis.x()) : 0.0;
  return m;
}

// Independent seeds for each random source, from the scenario seed.
std::uint64_t sub_seed(std::uint64_t seed, std::uint64_t stream) {
  return detail::hash64(seed, stream, 0x5eed);
}

double gauss(std::uint64_t seed, std::uint64_t a, std::uint64_t b) { return normal_draw(seed, a, b); }

struct StreamClock {
  double rate_hz = 0;
  std::int64_t k = 0;
  std::int64_t next() const { return from_seconds(static_cast<double>(k) / rate_hz); }
};

class Progress {
 public:
  Progress(std::ostream& os, bool on) : os_(os), on_(on) {}
  void update(double fraction, double t_s) {
    if (!on_) return;
    const int pct = static_cast<int>(std::clamp(fraction, 0.0, 1.0) * 100.0);
    if (pct == last_) return;
    last_ = pct;
    const int bar = pct * 30 / 100;
    os_ << "\r[" << std::string(bar, '#') << std::string(30 - bar, '.') << "] " << pct
        << "%  t = " << static_cast<int>(t_s * 10) / 10.0 << " s   " << std::flush;
  }
  void finish() {
    if (on_ && last_ >= 0) os_ << "\n";
  }

 private:
  std::ostream& os_;
  bool on_;
  int last_ = -1;
};

// Seed streams of the error budget's per-run draws (sub_seed of the scenario seed).
enum : std::uint64_t {
  kSeedStation = 101,
  kSeedGroundCamera = 102,
  kSeedEngine = 103,
  kSeedTerrain = 104,
  kSeedTiming = 105,
  kSeedExposure = 106,
  kSeedServo = 107,
};

// A stamp on a clock of the given granularity (the clock reads the tick at or before `t`).
std::int64_t quantized(double t_s, double resolution_s) {
  if (resolution_s <= 0) return from_seconds(t_s);
  return from_seconds(std::floor(t_s / resolution_s) * resolution_s);
}

// The vehicle at a past or future moment near a snapshot: the planar pose moved along the twist.
struct Snapshot {
  double t = 0;
  PlanarPose pose;
  double u = 0, v = 0, w = 0;  // forward, left, yaw rate at the axle centre
  PlanarPose at(double time_s) const {
    const double dt = time_s - t;
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    PlanarPose p = pose;
    p.x += (c * u - s * v) * dt;
    p.y += (s * u + c * v) * dt;
    p.theta = wrap_angle(pose.theta + w * dt);
    return p;
  }
};

// The ground camera as mounted and as calibrated (source camera_calibration): the true lens of a
// web camera, the mounting off by a measured amount; the calibration written for the graphs.
struct GroundCameraBuild {
  CameraSetup truth, written;
};
GroundCameraBuild build_ground_camera(const ErrorBudget& b, const CameraSetup& nominal,
                                      std::uint64_t seed) {
  GroundCameraBuild out{nominal, nominal};
  const CameraCalibrationSource& s = b.camera_calibration;
  if (!s.on) return out;
  const CameraModel& n = nominal.camera;
  Distortion d = n.distortion();
  d.k1 = s.k1;
  d.k2 = s.k2;
  out.truth.camera = CameraModel(n.width(), n.height(), n.fx(), n.fy(), n.cx(), n.cy(), d);
  // Mounting: the nominal one turned by the yaw and tilt errors, raised by the height error.
  const Eigen::Vector3d axis = nominal.body_T_camera.linear().col(2);
  const double pitch_down = std::asin(std::clamp(-axis.z(), -1.0, 1.0));
  const double horiz = std::hypot(axis.x(), axis.y());
  const double yaw = horiz > 1e-9 ? std::atan2(axis.y(), axis.x()) : 0.0;
  Eigen::Vector3d pos = nominal.body_T_camera.translation();
  pos.z() += s.height_std_m * gauss(seed, 1, 0);
  out.truth.body_T_camera = camera_mount(pos, pitch_down + s.tilt_std_rad * gauss(seed, 1, 1),
                                         yaw + s.yaw_std_rad * gauss(seed, 1, 2));
  // What a chessboard calibration of that camera gives.
  Distortion dc = d;
  dc.k1 += s.calib_k1_std * gauss(seed, 1, 3);
  const double f = 1.0 + s.calib_focal_std * gauss(seed, 1, 4);
  out.written.camera = CameraModel(n.width(), n.height(), n.fx() * f, n.fy() * f, n.cx(), n.cy(), dc);
  return out;
}

// Engine vibration: the firing frequency and its second harmonic, per channel its own phases.
class EngineVibration {
 public:
  EngineVibration(const EngineVibrationSource& s, std::uint64_t seed) : s_(s) {
    for (int i = 0; i < 6; ++i) phase_[i] = 2 * M_PI * detail::hash_unit(detail::hash64(seed, 0xe9, i));
  }
  PosePerturbation at(double t) const {
    const double w = 2 * M_PI * s_.frequency_hz * t;
    auto ch = [&](double a, int k) {
      return a * (std::sin(w + phase_[2 * k]) + 0.5 * std::sin(2 * w + phase_[2 * k + 1]));
    };
    return {ch(s_.height_m, 0), ch(s_.roll_rad, 1), ch(s_.pitch_rad, 2)};
  }

 private:
  EngineVibrationSource s_;
  double phase_[6] = {};
};

PosePerturbation add(PosePerturbation a, const PosePerturbation& b) {
  a.dz_m += b.dz_m;
  a.roll_rad += b.roll_rad;
  a.pitch_rad += b.pitch_rad;
  return a;
}

// A web camera's automatic exposure: the gain follows target / scene brightness with a lag.
class AutoExposure {
 public:
  explicit AutoExposure(double time_constant_s) : tau_(time_constant_s) {}
  double gain() const { return gain_; }
  // The frame just taken with gain(): its mean grey level, dt since the previous frame.
  void update(double mean_dn, double dt) {
    const double scene = mean_dn / gain_;
    if (!(scene > 1.0)) return;
    if (target_ <= 0) target_ = mean_dn;  // converged on the first view
    const double want = std::clamp(target_ / scene, 0.25, 4.0);
    gain_ += (want - gain_) * (1.0 - std::exp(-std::max(0.0, dt) / tau_));
  }

 private:
  double tau_;
  double gain_ = 1.0;
  double target_ = 0.0;
};

// Is the segment from `a` to `b` (world) blocked by the operator (vertical cylinder, body frame)?
bool hidden_by_operator(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                        const Eigen::Isometry3d& world_T_body, const StationParams& p) {
  if (!p.draw_operator) return false;
  const Eigen::Isometry3d body_T_world = world_T_body.inverse();
  const Eigen::Vector3d pa = body_T_world * a, pb = body_T_world * b;
  for (int k = 0; k <= 64; ++k) {
    const Eigen::Vector3d q = pa + (pb - pa) * (k / 64.0);
    if ((q.head<2>() - p.operator_body_xy).norm() < p.operator_radius_m && q.z() >= 0 &&
        q.z() <= p.operator_height_m)
      return true;
  }
  return false;
}

}  // namespace

Status generate_dataset(const Scenario& sc, const std::string& out_dir,
                        const GenerateOptions& options, std::ostream& progress_os,
                        GenerateResult* result) {
  const PowerTillerParams params;
  PowerTillerModel model(params);
  model.reset(state_at_axle_pose(params, sc.start));
  const ErrorBudget& eb = sc.errors;

  // Ground-camera realism: the clean scenario's parameters plus the budget's sources.
  RealismParams realism = sc.realism;
  if (eb.rolling_shutter_readout_s > 0) realism.readout_time_s = eb.rolling_shutter_readout_s;
  if (eb.dust.on) {
    realism.lens_dust_spots = eb.dust.spots;
    realism.lens_dust_opacity = eb.dust.opacity;
    realism.lens_dust_radius_px = eb.dust.radius_px;
  }
  if (eb.grass_motion.on && sc.texture == "cut_grass") {
    realism.grass_sway_m = eb.grass_motion.sway_m;
    realism.grass_sway_hz = eb.grass_motion.gust_hz;
    realism.grass_sway_size_m = eb.grass_motion.size_m;
  }
  if (!eb.illumination.on) {
    realism.cloud_cover = 0;
    realism.gain_drift = 0;
  }
  std::shared_ptr<const Terrain> terrain;
  if (eb.terrain.on || eb.sinkage.on) {
    TerrainParams tp;
    if (eb.terrain.on) {
      tp.ridge_amplitude_m = eb.terrain.ridge_amplitude_m;
      tp.ridge_spacing_m = eb.terrain.ridge_spacing_m;
      tp.clod_rms_m = eb.terrain.clod_rms_m;
      tp.clod_size_m = eb.terrain.clod_size_m;
    }
    if (eb.sinkage.on) {
      tp.sinkage_mean_m = eb.sinkage.mean_m;
      tp.sinkage_std_m = eb.sinkage.std_m;
      tp.sinkage_patch_m = eb.sinkage.patch_m;
    }
    tp.track_m = params.track_width;
    tp.seed = sub_seed(sc.seed, kSeedTerrain);
    terrain = std::make_shared<Terrain>(tp);
  }
  std::optional<EngineVibration> engine;
  if (eb.engine_vibration.on) engine.emplace(eb.engine_vibration, sub_seed(sc.seed, kSeedEngine));

  // Sensors.
  std::string err;
  std::shared_ptr<const GroundTexture> texture;
  if (sc.down.enabled || sc.front.enabled) {
    texture = make_texture(sc.texture, sub_seed(sc.seed, 1), sc.texel_size_m, &err);
    if (!texture) return Status::error("texture: " + err);
  }
  std::unique_ptr<GroundCameraRenderer> down, front;
  CameraSetup down_setup, front_setup;  // as calibrated (written); the renderers hold the truth
  if (sc.down.enabled) {
    if (!make_camera_setup(sc.down.preset, sc.down.width, sc.down.height, down_setup, &err))
      return Status::error(err);
    const GroundCameraBuild b =
        build_ground_camera(eb, down_setup, sub_seed(sc.seed, kSeedGroundCamera) ^ 0xd);
    down = std::make_unique<GroundCameraRenderer>(b.truth, texture, realism, sub_seed(sc.seed, 2));
    down_setup.camera = b.written.camera;
    if (terrain) down->set_terrain(terrain);
  }
  if (sc.front.enabled) {
    if (!make_camera_setup(sc.front.preset, sc.front.width, sc.front.height, front_setup, &err))
      return Status::error(err);
    const GroundCameraBuild b =
        build_ground_camera(eb, front_setup, sub_seed(sc.seed, kSeedGroundCamera) ^ 0xf);
    front = std::make_unique<GroundCameraRenderer>(b.truth, texture, realism, sub_seed(sc.seed, 3));
    front_setup.camera = b.written.camera;
    if (terrain) front->set_terrain(terrain);
  }
  std::optional<VibrationGenerator> vibration;
  if (sc.vibration) vibration.emplace(VibrationParams{}, sub_seed(sc.seed, 4));
  std::optional<StereoStation> station;
  LaggedPanTracker tracker(sc.station.lag_s);
  const bool station_errors = eb.any_station_source() || sc.preset == "thesis";
  StationBuild build;
  if (sc.station.enabled) {
    StationParams sp;
    sp.width = sc.station.width;
    sp.height = sc.station.height;
    sp.focal_px = sc.station.focal_px;
    sp.baseline_m = sc.station.baseline_m;
    sp.mount_height_m = sc.station.mount_height_m;
    sp.seed = sub_seed(sc.seed, 5);
    BallParams ball;
    if (!eb.ball_highlight) ball.specular = 0.0;
    if (!eb.illumination.on) {
      sp.cloud_opacity = 0;
      sp.gain_drift = 0;
    }
    build = draw_station_build(eb, sp, sub_seed(sc.seed, kSeedStation));
    sp.left_build = build.left;
    sp.right_build = build.right;
    sp.rig_roll_rad = build.rig_roll;
    sp.rig_pitch_rad = build.rig_pitch;
    sp.readout_time_s = eb.rolling_shutter_readout_s;
    if (eb.ball_occlusion.on) {
      sp.draw_operator = true;
      sp.operator_body_xy = Eigen::Vector2d(-eb.ball_occlusion.behind_m, 0.0);
      sp.operator_radius_m = eb.ball_occlusion.radius_m;
      sp.operator_height_m = eb.ball_occlusion.height_m;
    }
    station.emplace(sp, ball);
  }
  std::optional<HobbyServo> servo;
  if (station && eb.servo.on) servo.emplace(eb.servo, pan_towards(sc.start.x, sc.start.y));

  // Clocks.
  double gt_rate = sc.groundtruth_rate_hz;
  if (gt_rate <= 0) {
    gt_rate = std::max(sc.down.enabled ? sc.down.rate_hz : 0.0,
                       sc.front.enabled ? sc.front.rate_hz : 0.0);
    if (gt_rate <= 0) gt_rate = 30.0;
  }
  StreamClock gt_clock{gt_rate},
      act_clock{sc.actuators_rate_hz > 0 ? sc.actuators_rate_hz : gt_rate};
  StreamClock down_clock{sc.down.rate_hz}, front_clock{sc.front.rate_hz},
      station_clock{sc.station.rate_hz};
  std::optional<PathFollower> follower;
  StreamClock control_clock{sc.controller.rate_hz};
  if (!sc.path.empty()) follower.emplace(sc.path, sc.controller);

  std::int64_t end_ns = sc.duration_s > 0 ? from_seconds(sc.duration_s) : 0;
  std::int64_t limit_ns = end_ns;
  if (end_ns == 0 && sc.manoeuvre) end_ns = limit_ns = sc.manoeuvre->end_ns;
  if (end_ns == 0 && follower) {
    // Ends `settle_s` after the stop; the limit catches a vehicle that never gets there.
    limit_ns = from_seconds(follower->length() / 0.3 + 60.0);
  }

  io::DatasetWriter writer;
  Status st = writer.open(out_dir, options.force);
  if (!st) return st;
  auto fail = [&](const Status& s) {
    writer.abort();
    return s;
  };
  if (sc.down.enabled) st = writer.write_calibration("down", calibration_of(down_setup.camera));
  if (st && sc.front.enabled)
    st = writer.write_calibration("front", calibration_of(front_setup.camera));
  std::optional<double> curve_r2;
  if (st && station && station_errors) {
    // The two calibrations of the rig as built: a chessboard calibration (for a graph that
    // rectifies) and the thesis's range trend line (5.5). Written next to the dataset, copied in.
    const fs::path tmp = fs::path(out_dir + ".calib");
    std::error_code ec;
    fs::remove_all(tmp, ec);
    fs::create_directories(tmp, ec);
    std::string e;
    const std::uint64_t cs = sub_seed(sc.seed, kSeedStation) ^ 0xca;
    if (!write_chessboard_calibration(eb, *station, cs, (tmp / "stereo.yaml").string(), &e)) {
      st = Status::error("stereo calibration: " + e);
    } else {
      curve_r2 = write_range_curve(eb, *station, cs, (tmp / "range_curve.yaml").string(),
                                   (tmp / "range_points.yaml").string(), &e);
      if (!curve_r2) st = Status::error(e);
    }
    if (st) st = writer.copy_calibration(tmp);
    fs::remove_all(tmp, ec);
  } else if (st && station) {
    io::CameraCalibration k = calibration_of(station->camera());
    k.stereo = true;
    k.baseline_m = sc.station.baseline_m;
    k.T = cv::Vec3d(-sc.station.baseline_m, 0, 0);
    st = writer.write_calibration("stereo", k);
  }
  if (!st) return fail(st);

  // Ground cameras with the budget: frame timing (drops, jitter, stamp granularity) and auto
  // exposure; the previous stamp of each stream keeps them increasing.
  const FrameTimingSource& ft = eb.frame_timing;
  const std::uint64_t timing_seed = sub_seed(sc.seed, kSeedTiming);
  AutoExposure down_ae(eb.auto_exposure.time_constant_s), front_ae(eb.auto_exposure.time_constant_s);
  double down_ae_t = 0, front_ae_t = 0;
  std::int64_t down_last_stamp = -1, front_last_stamp = -1;
  auto frame_stamp = [&](std::uint64_t stream, std::int64_t k, std::int64_t t_exp,
                         std::int64_t* last, bool* dropped) {
    *dropped = false;
    if (!ft.on) return t_exp;
    if (detail::hash_unit(detail::hash64(timing_seed, stream, k, 3)) < ft.drop_probability) {
      *dropped = true;
      return t_exp;
    }
    const double arrival = to_seconds(t_exp) + ft.latency_s +
                           ft.jitter_std_s * std::clamp(gauss(timing_seed, stream, k), -3.0, 3.0);
    std::int64_t s = quantized(arrival, ft.resolution_s);
    if (*last >= 0 && s <= *last) s = *last + std::max<std::int64_t>(1, from_seconds(ft.resolution_s));
    *last = s;
    return s;
  };

  // Station cameras: each camera's exposure of the next pair, the vehicle there, auto exposure.
  struct PendingPair {
    std::int64_t grab = -1, left = -1, right = -1;
    std::optional<Snapshot> left_state, right_state;
  };
  PendingPair pending;
  const double readout = eb.rolling_shutter_readout_s;
  auto schedule_pair = [&](std::int64_t grab_ns) {
    pending = PendingPair{};
    pending.grab = grab_ns;
    if (!station_errors || !eb.stereo_sync.on) {
      pending.left = pending.right = grab_ns;
      return;
    }
    // Newest frame of each free-running camera whose transfer ended by the grab.
    const double avail = 0.5 * readout + eb.stereo_sync.transfer_s;
    const double g = to_seconds(grab_ns);
    pending.left = from_seconds(build.left_clock.newest_before(g, avail));
    pending.right = from_seconds(build.right_clock.newest_before(g, avail));
  };
  const double station_amb = station ? station->params().ambient_fraction : 0.35;
  const std::uint64_t exposure_seed = sub_seed(sc.seed, kSeedExposure);
  double station_ae_gain[2] = {1.0, 1.0};
  double station_ae_tau[2] = {eb.auto_exposure.time_constant_s * (1.0 + 0.2 * gauss(exposure_seed, 1, 0)),
                              eb.auto_exposure.time_constant_s * (1.0 + 0.2 * gauss(exposure_seed, 1, 1))};
  double station_ae_t = -1;
  double tracker_target = pan_towards(sc.start.x, sc.start.y);
  const std::uint64_t servo_seed = sub_seed(sc.seed, kSeedServo);
  std::int64_t station_last_stamp = -1;
  std::int64_t station_pairs_written = 0;

  // The body perturbation at time t (vibration, engine, terrain under the wheels at `pose`).
  auto perturbation = [&](double t, const PlanarPose& pose) {
    PosePerturbation p;
    if (vibration) p = vibration->at(t);
    if (engine) p = add(p, engine->at(t));
    if (terrain) p = add(p, terrain->vehicle_attitude(pose.x, pose.y, pose.theta));
    return p;
  };

  Progress bar(progress_os, options.progress);
  GenerateResult res;
  ActuatorCommand cmd = sc.manoeuvre ? sc.manoeuvre->command_at(0) : initial_command();
  std::int64_t t = 0;
  std::optional<std::int64_t> stop_ns;
  std::int64_t tracker_last = -1;
  double best_along = -1.0;
  std::int64_t best_along_ns = 0;
  std::size_t next_switch = 1;
  cv::Mat img;
  if (station) schedule_pair(station_clock.next());
  try {
    for (;;) {
      const std::int64_t horizon = end_ns > 0 ? end_ns : limit_ns;
      std::int64_t next = INT64_MAX;
      auto consider = [&](bool on, const StreamClock& c) {
        if (on && c.next() <= horizon) next = std::min(next, c.next());
      };
      consider(true, gt_clock);
      consider(true, act_clock);
      consider(sc.down.enabled, down_clock);
      consider(sc.front.enabled, front_clock);
      consider(sc.station.enabled, station_clock);
      consider(follower.has_value(), control_clock);
      if (sc.manoeuvre && next_switch < sc.manoeuvre->segments.size()) {
        const std::int64_t s = sc.manoeuvre->segments[next_switch].start_ns;
        if (s <= horizon) next = std::min(next, s);
      }
      if (station && station_clock.next() <= horizon) {
        // Station cameras exposed before the grab: stop there to record the vehicle.
        for (std::int64_t e : {pending.left, pending.right})
          if (e > t && e < next) next = e;
      }
      if (next == INT64_MAX) break;
      if (next > t) model.step(cmd, to_seconds(next - t));
      t = next;
      if (sc.manoeuvre) {
        while (next_switch < sc.manoeuvre->segments.size() &&
               sc.manoeuvre->segments[next_switch].start_ns <= t)
          ++next_switch;
        cmd = sc.manoeuvre->command_at(t);
      }
      const State& s = model.state();
      if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.theta)) {
        return fail(Status::error(
            "vehicle model state is not finite at t = " + std::to_string(to_seconds(t)) + " s"));
      }
      const PlanarPose pose = axle_pose(params, s);
      auto snapshot = [&]() {
        Snapshot n;
        n.t = to_seconds(t);
        n.pose = pose;
        axle_twist(params, s, n.u, n.v, n.w);
        return n;
      };
      if (station) {
        if (t == pending.left) pending.left_state = snapshot();
        if (t == pending.right) pending.right_state = snapshot();
      }
      if (follower && control_clock.next() == t) {
        cmd = follower->update(pose);
        ++control_clock.k;
        // Watchdog: a vehicle circling a point it cannot reach makes no progress along the path.
        const double along = follower->progress() * follower->length();
        if (along > best_along + 0.1) {
          best_along = along;
          best_along_ns = t;
        } else if (!follower->done() && t - best_along_ns > from_seconds(20.0)) {
          bar.finish();
          return fail(Status::error(
              "the vehicle made no progress along the planned path for 20 s (stuck at x = " +
              std::to_string(pose.x) + ", y = " + std::to_string(pose.y) +
              " m, t = " + std::to_string(to_seconds(t)) + " s); check the controller settings"));
        }
        if (follower->done() && !stop_ns) {
          stop_ns = t;
          if (end_ns == 0) end_ns = t + from_seconds(sc.controller.settle_s);
        }
      }
      if (gt_clock.next() == t) {
        msg::Pose2D p;
        p.x = pose.x;
        p.y = pose.y;
        p.theta = pose.theta;
        st = writer.write_groundtruth(t, p);
        if (!st) return fail(st);
        ++gt_clock.k;
        ++res.poses;
        tracker.add(t, pose.x, pose.y);
        tracker_last = t;
      }
      if (act_clock.next() == t) {
        st = writer.write_actuators(t, cmd);
        if (!st) return fail(st);
        ++act_clock.k;
      }
      auto frame_state = [&](std::int64_t index) {
        FrameState f;
        f.index = index;
        f.time_s = to_seconds(t);
        f.world_T_body = world_T_body_from_planar(pose.x, pose.y, pose.theta);
        if (vibration) f.perturbation = vibration->at(f.time_s);
        axle_twist(params, s, f.forward_speed_m_s, f.lateral_speed_m_s, f.yaw_rate_rad_s);
        if (engine || terrain) {
          const Snapshot n = snapshot();
          f.perturbation_at = [&perturbation, n](double dt) {
            return perturbation(n.t + dt, n.at(n.t + dt));
          };
          f.perturbation = f.perturbation_at(0.0);
        }
        return f;
      };
      auto ground_frame = [&](GroundCameraRenderer& r, const std::string& stream, std::uint64_t id,
                              StreamClock& clock, AutoExposure& ae, double& ae_t,
                              std::int64_t& last_stamp, std::int64_t& count) -> Status {
        bool dropped = false;
        const std::int64_t stamp = frame_stamp(id, clock.k, t, &last_stamp, &dropped);
        FrameState f = frame_state(clock.k);
        if (eb.auto_exposure.on) f.exposure_gain = ae.gain();
        r.render(f, img);
        if (eb.auto_exposure.on) {
          ae.update(cv::mean(img)[0], f.time_s - ae_t);
          ae_t = f.time_s;
        }
        ++clock.k;
        if (dropped) return Status::ok();
        ++count;
        return writer.write_image(stream, stamp, img);
      };
      if (sc.down.enabled && down_clock.next() == t) {
        st = ground_frame(*down, io::kDown, 1, down_clock, down_ae, down_ae_t, down_last_stamp,
                          res.frames_down);
        if (!st) return fail(st);
      }
      if (sc.front.enabled && front_clock.next() == t) {
        st = ground_frame(*front, io::kFront, 2, front_clock, front_ae, front_ae_t,
                          front_last_stamp, res.frames_front);
        if (!st) return fail(st);
      }
      if (station && station_clock.next() == t) {
        if (tracker_last != t) tracker.add(t, pose.x, pose.y);
        tracker_last = t;
        StationFrame f;
        f.index = station_clock.k;
        f.time_s = to_seconds(t);
        f.pan_rad = tracker.applied_pan(t);
        f.world_T_body = world_T_body_from_planar(pose.x, pose.y, pose.theta);
        msg::ServoCommand servo_msg;
        servo_msg.pan_angle = tracker.commanded_pan();
        servo_msg.applied_pan_angle = f.pan_rad;
        std::int64_t stamp = t;
        bool write = true;
        if (station_errors) {
          if (!pending.left_state) pending.left_state = snapshot();
          if (!pending.right_state) pending.right_state = snapshot();
          const Snapshot sl = *pending.left_state, sr = *pending.right_state;
          auto pan_at = [&](double time_s) {
            return servo ? servo->angle_at(time_s) : tracker.applied_pan(from_seconds(time_s));
          };
          // Rig and tractor at any moment of either exposure (the nearer snapshot, moved along
          // its twist); the tractor rocks on the terrain and vibrates, and the ball on its mast
          // with it.
          f.state_at = [&, sl, sr](double time_s, double* pan, Eigen::Isometry3d* body) {
            const Snapshot& n =
                std::abs(time_s - sl.t) <= std::abs(time_s - sr.t) ? sl : sr;
            const PlanarPose p = n.at(time_s);
            *pan = pan_at(time_s);
            *body = perturbed(world_T_body_from_planar(p.x, p.y, p.theta), perturbation(time_s, p));
          };
          f.left_time_s = sl.t;
          f.right_time_s = sr.t;
          if (eb.auto_exposure.on) {
            // Exposure follows the light with each camera's own lag; white balance wanders.
            const double light = station_amb + (1 - station_amb) * station->sun_factor(f.time_s);
            const double dt = station_ae_t < 0 ? 1e9 : f.time_s - station_ae_t;
            station_ae_t = f.time_s;
            Eigen::Vector3d* gains[2] = {&f.left_gain_bgr, &f.right_gain_bgr};
            for (int c = 0; c < 2; ++c) {
              // Converged gain: the image as bright as in full sun (light 1).
              station_ae_gain[c] += (1.0 / light - station_ae_gain[c]) *
                                    (1.0 - std::exp(-dt / std::max(1e-3, station_ae_tau[c])));
              const double x = f.time_s / eb.auto_exposure.awb_time_s;
              const double blue = std::exp(eb.auto_exposure.awb_std *
                                           detail::gradient_noise(x, 0.3 + c, detail::hash64(exposure_seed, 0xb, c)));
              const double red = std::exp(eb.auto_exposure.awb_std *
                                          detail::gradient_noise(x, 1.7 + c, detail::hash64(exposure_seed, 0xa, c)));
              *gains[c] = station_ae_gain[c] * Eigen::Vector3d(blue, 1.0, red);
            }
          }
          // What the station logs: the commanded angle, the servo's own read-back of where it
          // is (potentiometer: the horn, not the platform behind the gear play), and its clock.
          if (servo) {
            servo_msg.pan_angle = servo->target();
            servo_msg.applied_pan_angle = servo->motor_at(sr.t) +
                                          eb.servo.readback_std_rad * gauss(servo_seed, 2, f.index);
          } else {
            servo_msg.applied_pan_angle = pan_at(sr.t);
          }
          if (eb.clock.on) {
            stamp = quantized(f.time_s + build.clock_offset_s + build.clock_drift * f.time_s,
                              eb.clock.resolution_s);
            if (stamp < 0 || stamp <= station_last_stamp) write = false;
          }
        }
        StereoImages pair = station->render(f);
        if (servo) {
          // The tracking law (stereo.servo_tracker): the ball's column in the right image moves
          // the target; the command leaves one processing loop after the grab.
          const Snapshot& n = *pending.right_state;
          double pan = 0;
          Eigen::Isometry3d body;
          f.state_at(n.t, &pan, &body);
          const Eigen::Isometry3d world_T_right =
              station->world_T_rig_built(pan) * station->rig_T_camera_built(true);
          const Eigen::Vector3d ball = station->ball_world(body);
          const Eigen::Vector3d pc = world_T_right.inverse() * ball;
          const bool hidden =
              hidden_by_operator(world_T_right.translation(), ball, body, station->params());
          if (pc.z() > 0.1 && !hidden) {
            const double u = station->camera_built(true).project(pc).x();
            const double cx = 0.5 * (station->params().width - 1);
            const double e = std::atan((u - cx) / station->params().focal_px);
            if (std::abs(e) > eb.servo.tracker_deadband_rad) {
              const double step = std::clamp(-eb.servo.tracker_gain * e, -0.8 / sc.station.rate_hz,
                                             0.8 / sc.station.rate_hz);
              tracker_target = std::clamp(tracker_target + step, -M_PI / 2 - 0.1, 0.1);
              servo->command(f.time_s + eb.servo.processing_s, tracker_target);
            }
          }
        }
        if (write) {
          st = writer.write_stereo(stamp, pair.left, pair.right);
          if (!st) return fail(st);
          st = writer.write_servo(stamp, servo_msg);
          if (!st) return fail(st);
          station_last_stamp = stamp;
          ++res.pairs;
          ++station_pairs_written;
        }
        ++station_clock.k;
        schedule_pair(station_clock.next());
      }
      const double frac =
          follower && sc.duration_s <= 0
              ? follower->progress()
              : static_cast<double>(t) / static_cast<double>(std::max<std::int64_t>(horizon, 1));
      bar.update(frac, to_seconds(t));
    }
  } catch (const std::exception& e) {
    bar.finish();
    return fail(Status::error(std::string("simulation failed at t = ") +
                              std::to_string(to_seconds(t)) + " s: " + e.what()));
  }
  bar.finish();
  if (follower && !follower->done() && sc.duration_s <= 0) {
    return fail(Status::error("the vehicle did not reach the end of the planned path within " +
                              std::to_string(to_seconds(limit_ns)) + " s (controller settings?)"));
  }
  res.simulated_s = to_seconds(t);
  res.range_curve_r_squared = curve_r2.value_or(0.0);

  io::DatasetInfo info;
  info.name = sc.name;
  info.scenario = sc.file;
  info.seed = sc.seed;
  info.generator = "furrow sim";
  if (sc.down.enabled) info.cameras["down"] = mounting_of(down_setup.body_T_camera);
  if (sc.front.enabled) info.cameras["front"] = mounting_of(front_setup.body_T_camera);
  if (station) {
    io::StationInfo si;
    si.mount_height_m = sc.station.mount_height_m;
    si.baseline_m = sc.station.baseline_m;
    info.station = si;
  }
  st = writer.finish(info);
  if (!st) return st;
  if (result) *result = res;
  return Status::ok();
}

}  // namespace furrow::sim
