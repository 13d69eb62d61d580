// SPDX-License-Identifier: Apache-2.0
#pragma once
// Synthetic downward and forward-tilted camera images of the ground (thesis 4.3.1, 4.4.1, 7.1).
//
// Per pixel: distorted pixel -> undistorted ray (table built once per camera) -> exact
// intersection with the ground plane z = 0 -> texture albedo prefiltered for the pixel's ground
// footprint (mip levels, bilinear). A camera looking straight down maps the undistorted ray to the
// ground affinely, so that path needs no division and one mip level; tilted or vibrating cameras
// take the projective path, and rays above the horizon see a plain sky.
// Then the realism chain, every effect a RealismParams field:
//   motion blur (box along the image motion over the exposure) -> illumination (sun, ambient sky
//   light, moving cloud shadows, the vehicle's own shadow) x slowly drifting gain x vignetting ->
//   shot + read noise -> 8-bit quantization.
// All randomness comes from (renderer seed, frame index) and the frame time, so a frame is
// bit-identical on every run. The per-pixel loops have AVX2 versions chosen at run time and
// portable scalar ones; both give the same bytes (see detail::simd_enabled()).
//
// Thread safety: render() uses scratch buffers held by the instance; do not call it concurrently
// on one instance (use one renderer per thread). Everything else is const.
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "sim/render/camera_model.hpp"
#include "sim/render/ground_texture.hpp"

namespace furrow::sim {

// Small rigid perturbation of the body about its own origin, e.g. from engine vibration and
// uneven ground. Positive pitch is nose down (right-handed about body y, which points left).
struct PosePerturbation {
  double dz_m = 0.0;
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
};
// world_T_body with the perturbation applied in the body frame.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& world_T_body, const PosePerturbation& p);

struct VibrationParams {
  double height_std_m = 0.003;      // std of the body height change
  double roll_std_rad = 0.005;      // std of roll (0.29 deg)
  double pitch_std_rad = 0.007;     // std of pitch (0.40 deg)
  double min_frequency_hz = 0.8;    // band of the vibration spectrum
  double max_frequency_hz = 12.0;
};

// Seeded vibration: per channel, a sum of sinusoids with log-uniform random frequencies and
// random phases, scaled to the requested std. A pure function of time: at(t) is the same for
// every call and every run.
class VibrationGenerator {
 public:
  explicit VibrationGenerator(const VibrationParams& params = {}, std::uint64_t seed = 1);
  PosePerturbation at(double time_s) const;

 private:
  static constexpr int kTerms = 6;
  struct Channel {
    double amplitude = 0;
    double omega[kTerms] = {};
    double phase[kTerms] = {};
    double value(double t) const;
  };
  Channel height_, roll_, pitch_;
};

struct RealismParams {
  // Exposure and sensor.
  double white_level_dn = 360.0;         // DN of albedo 1 in full sun at gain 1 (soil ~130 DN)
  double exposure_time_s = 0.004;        // motion blur = image motion during this time
  double read_noise_dn = 1.2;            // std of Gaussian read noise, DN
  double conversion_gain_e_per_dn = 8.0; // electrons per DN; shot variance = signal / this
  double gain_drift = 0.06;              // peak relative change of the slow auto-exposure gain
  double gain_drift_time_s = 6.0;        // time scale of that drift
  double vignetting = 0.25;              // relative fall-off at the image corners
  // Illumination.
  double ambient_fraction = 0.35;        // sky light share of full-sun illumination
  double cloud_cover = 0.3;              // share of the ground under cloud shadow (approx.)
  double cloud_size_m = 40.0;            // typical cloud-shadow size on the ground
  double cloud_speed_m_s = 3.0;          // cloud drift speed (direction from the seed)
  double cloud_opacity = 0.8;            // share of direct sun a cloud removes
  // The vehicle's own shadow: a box in the body frame lit by the sun.
  double shadow_strength = 1.0;          // 1: the box blocks all direct sun; 0: no shadow
  double sun_azimuth_rad = 2.6;          // world frame, towards the sun, CCW from world +x
  double sun_elevation_rad = 0.75;       // 43 deg
  Eigen::Vector3d shadow_box_min{-0.9, -0.45, 0.25};  // body frame, metres
  Eigen::Vector3d shadow_box_max{0.45, 0.45, 1.10};
  double sky_albedo = 0.8;               // brightness of sky pixels (tilted cameras)
  // Thesis-conditions sources (docs/simulator.md, "Error budget"); the defaults switch them off
  // and leave the frames exactly as without them.
  // Rolling shutter: rows are read one after the other over this time, top row first; row y is
  // exposed (y + 0.5 - h / 2) / h * readout_time_s after the frame time (the centre row).
  double readout_time_s = 0.0;
  // Dust on the lens: out-of-focus dark spots fixed in the image (on the vignetting grid).
  int lens_dust_spots = 0;
  double lens_dust_opacity = 0.0;        // peak light loss of a spot
  double lens_dust_radius_px = 30.0;     // 1/e radius at 640 px image width (scales with it)
  // Cut grass moved by the wind: the visible blades shift by up to about this much on the ground.
  double grass_sway_m = 0.0;
  double grass_sway_hz = 1.5;            // gust frequency
  double grass_sway_size_m = 0.08;       // size of the patches that move together
};

class Terrain;

struct FrameState {
  std::int64_t index = 0;   // frame number: with the renderer seed, seeds the sensor noise
  double time_s = 0.0;      // drives clouds and gain drift
  Eigen::Isometry3d world_T_body = Eigen::Isometry3d::Identity();  // at mid-exposure
  PosePerturbation perturbation;
  // Body twist during the exposure (motion blur): forward, leftward speed, yaw rate. With a
  // rolling shutter (RealismParams::readout_time_s) it also moves the body from row to row.
  double forward_speed_m_s = 0.0;
  double lateral_speed_m_s = 0.0;
  double yaw_rate_rad_s = 0.0;
  // Perturbation dt seconds after time_s (rolling shutter: each row its own vibration and
  // terrain attitude). Empty: `perturbation` for every row.
  std::function<PosePerturbation(double dt)> perturbation_at;
  // Auto-exposure gain applied to the whole frame (1: none).
  double exposure_gain = 1.0;
};

struct CameraSetup {
  CameraModel camera;
  Eigen::Isometry3d body_T_camera = Eigen::Isometry3d::Identity();
};
// Tractor (thesis 7.1): 640x480 web camera looking straight down 0.75 m ahead of the axle at
// 0.60 m height, f = 600 px (56 deg horizontal field of view) so 1.0 mm per pixel, mild barrel
// distortion of a consumer lens.
CameraSetup tractor_downward_setup();
// Rover (thesis 4.3.1): straight down at 0.50 m, field of view 23 x 17 cm. At 320x240 this is the
// thesis' 0.072-0.074 cm per pixel; at 640x480 half that.
CameraSetup rover_downward_setup(int width = 640, int height = 480);
// Forward camera (thesis 4.4.1-4.4.3): 640x480, 56 deg, 1.0 m high at the front, tilted so the
// principal ray meets the ground 3 m ahead (eq. 4.7).
CameraSetup forward_tilted_setup();

class GroundCameraRenderer {
 public:
  GroundCameraRenderer(CameraSetup setup, std::shared_ptr<const GroundTexture> texture,
                       RealismParams realism = {}, std::uint64_t seed = 1);
  // Uneven ground (parallax) instead of the plane z = 0; null = the plane.
  void set_terrain(std::shared_ptr<const Terrain> terrain);

  // Renders the frame into `out` (CV_8UC1 at the camera size, reallocated only when needed).
  void render(const FrameState& frame, cv::Mat& out);
  cv::Mat render(const FrameState& frame);

  // Camera pose the frame was rendered with (ground truth for tests and datasets).
  Eigen::Isometry3d world_T_camera(const FrameState& frame) const;
  // Image motion (px) over the exposure at the image centre, the motion-blur vector.
  Eigen::Vector2d blur_vector(const FrameState& frame) const;

  const CameraModel& camera() const { return setup_.camera; }
  const Eigen::Isometry3d& body_T_camera() const { return setup_.body_T_camera; }
  const RealismParams& realism() const { return realism_; }

  // Motion blur as taps along the dominant image axis (internal; public for the row kernels).
  struct BlurTap {
    int major_offset, minor_offset;
    float weight, frac;
  };
  struct BlurPlan {
    bool vertical = true;
    std::vector<BlurTap> taps;
  };

 private:
  // world_T_camera of every row (one entry: the same for all rows).
  void render_albedo(const std::vector<Eigen::Isometry3d>& rows, float* albedo, int stride);
  // Ground offsets (parallax of the relief, swaying grass) on the illumination grid's nodes.
  void ground_offsets(const FrameState& frame, const std::vector<Eigen::Isometry3d>& rows);
  BlurPlan blur_plan(const Eigen::Vector2d& blur) const;
  void illumination_grid(const FrameState& frame, const Eigen::Isometry3d& world_T_camera);
  // Per row: motion blur (when `blur`), illumination x gain x vignetting, noise, quantization.
  void finish(const FrameState& frame, const BlurPlan* blur, cv::Mat& out);

  CameraSetup setup_;
  std::shared_ptr<const GroundTexture> texture_;
  RealismParams realism_;
  std::uint64_t seed_;
  std::vector<float> ray_x_, ray_y_;  // undistorted normalized ray per pixel
  std::vector<float> node_ray_x_, node_ray_y_;  // the same per coarse grid node
  std::vector<double> cloud_ray_x_, cloud_ray_y_;  // the same per cloud grid node
  std::vector<float> vignette_;       // per coarse grid node
  std::vector<float> gauss_;          // inverse normal CDF table
  // Scratch.
  std::vector<float> albedo_, gain_grid_;
  int albedo_margin_ = 0, albedo_stride_ = 0;  // albedo_ rows: margin, width, margin
  std::vector<float> blurred_, row_gain_, pixel_gain_, noise_;  // one row each
  std::vector<std::uint64_t> noise_words_;
  std::vector<float> row_dx_, row_dy_, row_fp_, row_sky_;
  int grid_w_ = 0, grid_h_ = 0;
  std::shared_ptr<const Terrain> terrain_;
  std::vector<float> off_x_, off_y_;          // per grid node, metres (empty: no offsets)
  std::vector<float> row_off_x_, row_off_y_;  // one row, per grid node
  std::vector<Eigen::Isometry3d> row_poses_;
};

}  // namespace furrow::sim
