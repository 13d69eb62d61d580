// SPDX-License-Identifier: Apache-2.0
#pragma once
// The error budget of the thesis's hardware (docs/simulator.md, "Error budget"): the sources of
// error a real field run with web cameras has and an ideal simulator lacks, each a named switch
// with its magnitude and a physical justification (a datasheet value, a literature figure, a
// number from the thesis, or a measurement on real data in ../shared/data). `realism: {preset:
// thesis}` turns every source on at these defaults; each can be switched off (`name: false`) or
// given other magnitudes (`name: {field: value}`) on its own. Every source draws its random
// numbers from its own seed stream, so switching one off leaves the others' draws unchanged.
//
// The models that live outside the renderers are here, as plain classes: the hobby servo of the
// pan platform, the free-running web-camera clocks, and the two calibrations written into the
// dataset (the chessboard calibration a rectifying graph reads, and the thesis's disparity-range
// trend line).
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/render/renderer.hpp"
#include "sim/render/stereo_station.hpp"
#include "sim/render/terrain.hpp"

namespace furrow::sim {

// ---- stereo station ----------------------------------------------------------------------------

struct StereoCalibrationSource {
  bool on = false;
  // The rig as built: two web cameras of one model fixed on the platform by hand (thesis 5.2).
  // Magnitudes from the real pair ../shared/data/calibration/chessboard_stereo (docs/
  // calibration.md, scripts/calibration_jackknife.sh): focal lengths 0.64 % apart (= sqrt(2)
  // sigma), principal points 4-23 px off the image centre, k1 -0.284 / -0.297, the right camera
  // turned by 6.6, 4.0 and -3.5 mrad against the left (5 mrad = sqrt(2) x 3.5 per camera).
  double focal_spread = 0.0045;          // relative std of each camera's focal length
  double principal_point_std_px = 12.0;  // std of cx, cy about the image centre
  double k1 = -0.29, k2 = 0.10;          // radial distortion of the lens model
  double k1_spread = 0.01;               // std between units
  double rotation_std_rad = 0.0035;      // each camera's yaw / pitch / roll on the platform
  double baseline_std_m = 0.002;         // cameras placed with a ruler
  double alignment_std_px = 0.7;         // rows of the two images aligned by eye on the tag
  // A chessboard calibration of that rig (calib/stereo.yaml, what `furrow calibrate stereo`
  // writes) recovers it up to these errors, the jackknife standard errors of a real calibration
  // (scripts/calibration_jackknife.sh on the 13 real pairs): each rectified view is off by a
  // rotation of 0.10 mrad about the baseline (rows) and 0.35 mrad about the vertical (a disparity
  // offset, 0.25 px at 700 px), the focal length by 0.13 %, the baseline by 0.14 %. Principal
  // point errors (1.3 px alone) trade off against those rotations in the fit and are in them.
  double calib_focal_std = 0.0013;       // relative
  double calib_row_std_rad = 0.00010;
  double calib_disparity_std_rad = 0.00035;
  double calib_baseline_std = 0.0014;    // relative
  // The thesis's own calibration (5.5, Fig. 5.5): the ball's disparity at taped ranges and a trend
  // line through it (calib/range_curve.yaml + calib/range_points.yaml). The thesis gives neither
  // the ranges nor the model; every metre over its usable 15 m, from 3 m (nearer, the ball on the
  // mast leaves the upper image half), and a second-order trend line.
  double curve_min_m = 3.0, curve_max_m = 15.0, curve_step_m = 1.0;
  double tape_std_m = 0.02;
  std::string curve_model = "poly2";     // a spreadsheet trend line; "inverse" = eq. 5.12
};

struct StereoSyncSource {
  bool on = false;
  // Two USB web cameras stream on their own clocks; the station grabs the newest frame of each.
  double camera_fps = 30.0;
  double clock_ppm_std = 50.0;           // crystal tolerance of each camera's frame clock
  double transfer_s = 0.030;             // exposure end to frame available (USB 2 transfer of VGA)
};

struct AutoExposureSource {
  bool on = false;
  // Consumer web cameras adjust exposure and white balance on their own, with a lag.
  double time_constant_s = 0.6;          // exposure control
  double awb_std = 0.05;                 // relative std of the red and blue gains (colour constancy)
  double awb_time_s = 10.0;              // time scale of their wandering
};

struct BallOcclusionSource {
  bool on = false;
  // The operator walking behind the tractor holding the handles (manual driving, thesis 7).
  double behind_m = 1.3, radius_m = 0.22, height_m = 1.75;
};

struct ServoSource {
  bool on = false;
  // Hobby servo on the pan platform, commanded from the tag's image position at 5 Hz.
  double max_rate_rad_s = 5.2;           // 0.20 s / 60 deg at 4.8 V
  double deadband_rad = 0.0070;          // 4 us of the pulse at ~9.5 us / deg = 0.4 deg
  double backlash_rad = 0.0087;          // 0.5 deg of gear play between the horn and the platform
  double readback_std_rad = 0.0030;      // potentiometer read through a 10-bit ADC, with noise
  double tracker_gain = 0.6;             // the tracking law of stereo.servo_tracker
  double tracker_deadband_rad = 0.02;
  double processing_s = 0.15;            // grab to command (one 5 Hz loop of image processing)
};

struct RigLevelSource {
  bool on = false;
  double tilt_std_rad = 0.0087;          // tripod levelled by eye: 0.5 deg per axis
};

struct ClockSource {
  bool on = false;
  // Two computers whose system times were synchronized before the run (thesis 7.1).
  double offset_std_s = 0.05;            // NTP on a LAN / careful manual sync: tens of ms
  double drift_ppm_std = 50.0;           // PC crystal tolerance
  double resolution_s = 0.015625;        // Windows system time granularity (64 Hz tick)
};

// ---- ground cameras ----------------------------------------------------------------------------

struct TerrainSource {
  bool on = false;
  // Tilled seedbed: random roughness 10-25 mm RMS (Allmaras et al. 1966; Zobeck & Onstad 1987),
  // ridges of the tilling passes.
  double ridge_amplitude_m = 0.015;
  double ridge_spacing_m = 0.45;
  double clod_rms_m = 0.012;
  double clod_size_m = 0.06;
};

struct SinkageSource {
  bool on = false;
  // Bekker pressure-sinkage for a 350 kg two-wheel tractor (57 kPa under 0.15 x 0.2 m tyre
  // patches) on loose to firm loam: 1-4 cm (Wong, Theory of Ground Vehicles, Table 2.3).
  double mean_m = 0.02;
  double std_m = 0.008;
  double patch_m = 2.0;
};

struct EngineVibrationSource {
  bool on = false;
  // Single-cylinder four-stroke diesel at 2200-2400 rpm fires at 18-20 Hz; the camera bracket on
  // the frame rocks at that frequency and its second harmonic.
  double frequency_hz = 19.0;
  double pitch_rad = 0.003, roll_rad = 0.002, height_m = 0.0005;  // amplitudes
};

struct DustSource {
  bool on = false;
  int spots = 8;                         // dust specks on the lens, out of focus
  double opacity = 0.3;
  double radius_px = 25.0;
};

struct GrassMotionSource {
  bool on = false;
  double sway_m = 0.003;                 // blade tips moved by the wind
  double gust_hz = 1.5;
  double size_m = 0.08;
};

struct IlluminationSource {
  // Sun and passing clouds, slow gain drift: the clean scenarios' RealismParams (on by default).
  bool on = true;
};

struct FrameTimingSource {
  bool on = false;
  // A web camera read by a busy laptop (thesis 4.4.5: 15 fps processing).
  double drop_probability = 0.03;
  double jitter_std_s = 0.004;           // USB / scheduler jitter of the arrival stamp
  double latency_s = 0.030;              // exposure to arrival
  double resolution_s = 0.015625;        // stamp granularity (Windows system time)
};

struct CameraCalibrationSource {
  bool on = false;
  // Downward / forward web camera: its lens, its chessboard calibration, its mounting.
  double k1 = -0.29, k2 = 0.10;          // the real web cameras above (the preset lenses: -0.08)
  double calib_focal_std = 0.002;        // relative error of the calibrated focal length
  double calib_k1_std = 0.005;
  double height_std_m = 0.005;           // mount height measured with a tape
  double yaw_std_rad = 0.0175;           // camera turned on its bracket: 1 deg
  double tilt_std_rad = 0.0175;          // not exactly straight down: 1 deg
};

struct ErrorBudget {
  StereoCalibrationSource stereo_calibration;
  StereoSyncSource stereo_sync;
  double rolling_shutter_readout_s = 0.0;  // source `rolling_shutter` (0 = off)
  AutoExposureSource auto_exposure;
  BallOcclusionSource ball_occlusion;
  bool ball_highlight = true;              // the ball's specular highlight (clean scene: on)
  ServoSource servo;
  RigLevelSource rig_level;
  ClockSource clock;
  TerrainSource terrain;
  SinkageSource sinkage;
  EngineVibrationSource engine_vibration;
  DustSource dust;
  GrassMotionSource grass_motion;
  IlluminationSource illumination;
  FrameTimingSource frame_timing;
  CameraCalibrationSource camera_calibration;

  // Every source at the thesis's hardware (`realism: {preset: thesis}`).
  static ErrorBudget thesis();
  // Source names in the order of docs/simulator.md's table.
  static const std::vector<std::string>& source_names();
  bool any_station_source() const;
};

// Standard normal draw number `i` of stream `stream` of `seed` (Box-Muller on two hashes): a pure
// function, so a draw never depends on how many others were made before it.
double normal_draw(std::uint64_t seed, std::uint64_t stream, std::uint64_t i);

// ---- models ------------------------------------------------------------------------------------

// Hobby servo driving the pan platform: the motor runs at max_rate towards the target and stops
// within deadband / 2 of it; the platform lags the motor by half the gear backlash in the direction
// of the last motion. angle_at() and motor_at() are pure functions of the command history, so the
// angle is known at any past time (each camera's exposure, each row).
class HobbyServo {
 public:
  HobbyServo(const ServoSource& s, double initial_rad);
  // A new target at time t (seconds, non-decreasing).
  void command(double t, double target_rad);
  double motor_at(double t) const;
  double angle_at(double t) const;  // the platform
  double target() const { return segments_.back().target; }

 private:
  struct Segment {
    double t0, motor0, target;
    int dir;  // direction of the last motion before / during this segment: +1, -1
  };
  const Segment& segment_at(double t, std::size_t* index) const;
  double motor_in(const Segment& s, double t, int* dir) const;
  ServoSource p_;
  std::vector<Segment> segments_;
  std::vector<double> platform0_;  // platform angle at each segment's start
};

// A free-running camera frame clock: frame k exposed (mid-exposure) at phase + k / (fps (1 + e)).
struct CameraClock {
  double period_s = 1.0 / 30.0;
  double phase_s = 0.0;
  // Mid-exposure time of the newest frame whose transfer finished by `t`.
  double newest_before(double t, double exposure_to_available_s) const;
};

// Draws of the sources that are fixed for a whole run (the rig as built, the clocks, the
// calibration errors), from the scenario seed.
struct StationBuild {
  std::optional<StationCameraBuild> left, right;
  double rig_roll = 0, rig_pitch = 0;
  CameraClock left_clock, right_clock;
  double clock_offset_s = 0, clock_drift = 0;
};
StationBuild draw_station_build(const ErrorBudget& b, const StationParams& nominal,
                                std::uint64_t seed);

// The chessboard calibration of the rig as built (OpenCV stereo file: camera_matrix_left/_right,
// distortion, R, T, R1, R2, P1, P2, Q, baseline, as `furrow calibrate stereo` writes), with the
// calibration errors of `b`. Writes `path`.
bool write_chessboard_calibration(const ErrorBudget& b, const StereoStation& rig,
                                  std::uint64_t seed, const std::string& path, std::string* error);

// The thesis's range calibration (5.5): the ball centred in the right image at each taped range
// on the rig's axis, its disparity measured as the thesis's integer template match does, a
// trend line through (disparity, taped range). Writes the curve (stereo.range_bearing's format)
// and the points; returns R^2 of the fit.
std::optional<double> write_range_curve(const ErrorBudget& b, const StereoStation& rig,
                                        std::uint64_t seed, const std::string& curve_path,
                                        const std::string& points_path, std::string* error);

}  // namespace furrow::sim
