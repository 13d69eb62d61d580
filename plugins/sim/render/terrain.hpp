// SPDX-License-Identifier: Apache-2.0
#pragma once
// Uneven field surface for the synthetic cameras and the vehicle (thesis 4.4.4: "the flow field is
// perturbed by unmodeled effects such as tracking error, variations in the height of the ground
// surface"; 7.1: a field driven in a tilling pattern).
//
// The surface is z = h(x, y) around the nominal ground plane z = 0:
//   ridges:  A cos(2 pi s / spacing), s across the ridges (tilling passes leave them along the
//            pass direction, world x by default),
//   clods:   random relief with RMS `clod_rms_m` and correlation length about `clod_size_m`
//            (two periodic gradient-noise tiles at mutually irrational scales, so the sum never
//            repeats within the field).
// Soft soil lets the wheels sink: sinkage(x, y) = mean + a smooth random variation over patches
// of `sinkage_patch_m` (wetter or looser soil), never negative.
//
// The camera renderer intersects its rays with h (parallax: relief closer to the camera moves
// faster through the image), and vehicle_attitude() sets the body's height, roll and pitch from
// the ground under the wheels and the tail support, so camera height and attitude change from
// frame to frame as the wheels roll over ridges and clods.
//
// No framework types. Thread safety: const methods are reentrant after construction.
#include <cstdint>
#include <vector>

#include "sim/render/renderer.hpp"

namespace furrow::sim {

struct TerrainParams {
  double ridge_amplitude_m = 0.0;      // half the peak-to-valley height of the tilling ridges
  double ridge_spacing_m = 0.45;       // distance between ridges
  double ridge_direction_rad = 0.0;    // the ridges run along this world direction
  double clod_rms_m = 0.0;             // RMS height of the clods
  double clod_size_m = 0.05;           // correlation length of the clod relief
  double sinkage_mean_m = 0.0;         // mean wheel sinkage
  double sinkage_std_m = 0.0;          // spatial standard deviation of the sinkage
  double sinkage_patch_m = 2.0;        // size of softer / firmer soil patches
  // Vehicle geometry for vehicle_attitude(): wheels at (0, +-track/2) in the body frame, tail
  // support (depth bar / tail wheel under the handles) at (tail_x, 0); each contact averages the
  // surface over `contact_length_m` along the heading (tyre patch bridging small clods).
  double track_m = 0.6;
  double tail_x_m = -0.9;
  double contact_length_m = 0.12;
  std::uint64_t seed = 1;
};

class Terrain {
 public:
  explicit Terrain(const TerrainParams& params);

  const TerrainParams& params() const { return params_; }
  // True when the surface is the plane z = 0 and nothing sinks.
  bool flat() const { return flat_; }
  bool has_relief() const { return relief_; }

  // Surface height at a world point, m.
  double height(double x, double y) const;
  // Wheel sinkage at a world point, m (>= 0).
  double sinkage(double x, double y) const;
  // Perturbation of the body frame (origin at the axle centre on the nominal ground) for the
  // vehicle standing at (x, y, theta): height = mean wheel contact height - sinkage, roll from the
  // two wheels, pitch (nose down positive) from the axle against the tail support.
  PosePerturbation vehicle_attitude(double x, double y, double theta) const;

 private:
  double tile_height(const std::vector<float>& tile, double u, double v) const;
  double contact(double x, double y, double c, double s, bool sink) const;

  TerrainParams params_;
  bool flat_ = true, relief_ = false;
  static constexpr int kTile = 256;
  std::vector<float> clod_a_, clod_b_, soft_;  // periodic tiles, unit RMS
  double cos_r_ = 1, sin_r_ = 0;               // ridge direction
  double rot_b_c_ = 1, rot_b_s_ = 0;           // rotation of the second clod tile
};

}  // namespace furrow::sim
