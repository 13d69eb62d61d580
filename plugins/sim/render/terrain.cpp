// SPDX-License-Identifier: Apache-2.0
#include "sim/render/terrain.hpp"

#include <algorithm>
#include <cmath>

#include "sim/render/ground_texture.hpp"

namespace furrow::sim {

using detail::gradient_noise;
using detail::hash64;
using detail::hash_unit;

namespace {

// A periodic tile of `octaves` gradient-noise octaves scaled to unit RMS. `cells` lattice cells
// span the tile at the base octave.
std::vector<float> noise_tile(int size, int cells, int octaves, std::uint64_t seed) {
  std::vector<double> v(static_cast<size_t>(size) * size, 0.0);
  double amp = 1.0;
  for (int o = 0; o < octaves; ++o) {
    const int period = cells << o;
    const double scale = static_cast<double>(period) / size;
    for (int j = 0; j < size; ++j)
      for (int i = 0; i < size; ++i)
        v[static_cast<size_t>(j) * size + i] +=
            amp * gradient_noise(i * scale, j * scale, hash64(seed, 0x7e22, o), period);
    amp *= 0.5;
  }
  double mean = 0, sq = 0;
  for (double x : v) mean += x;
  mean /= v.size();
  for (double x : v) sq += (x - mean) * (x - mean);
  const double rms = std::sqrt(sq / v.size());
  std::vector<float> out(v.size());
  for (size_t k = 0; k < v.size(); ++k) out[k] = static_cast<float>((v[k] - mean) / rms);
  return out;
}

}  // namespace

Terrain::Terrain(const TerrainParams& p) : params_(p) {
  relief_ = p.ridge_amplitude_m > 0 || p.clod_rms_m > 0;
  flat_ = !relief_ && p.sinkage_mean_m <= 0 && p.sinkage_std_m <= 0;
  cos_r_ = std::cos(p.ridge_direction_rad);
  sin_r_ = std::sin(p.ridge_direction_rad);
  const double a = 2 * M_PI * hash_unit(hash64(p.seed, 0x3a));
  rot_b_c_ = std::cos(a);
  rot_b_s_ = std::sin(a);
  if (p.clod_rms_m > 0) {
    // 4 texels per lattice cell: one cell is about one clod across.
    clod_a_ = noise_tile(kTile, kTile / 4, 2, hash64(p.seed, 0xc1a));
    clod_b_ = noise_tile(kTile, kTile / 4, 2, hash64(p.seed, 0xc1b));
  }
  if (p.sinkage_std_m > 0) soft_ = noise_tile(kTile, 8, 2, hash64(p.seed, 0x50f7));
}

double Terrain::tile_height(const std::vector<float>& tile, double u, double v) const {
  // u, v in texels; bilinear, periodic.
  const double fu = std::floor(u), fv = std::floor(v);
  const int iu = static_cast<int>(static_cast<std::int64_t>(fu) & (kTile - 1));
  const int iv = static_cast<int>(static_cast<std::int64_t>(fv) & (kTile - 1));
  const int iu1 = (iu + 1) & (kTile - 1), iv1 = (iv + 1) & (kTile - 1);
  const double tu = u - fu, tv = v - fv;
  const double a = tile[static_cast<size_t>(iv) * kTile + iu];
  const double b = tile[static_cast<size_t>(iv) * kTile + iu1];
  const double c = tile[static_cast<size_t>(iv1) * kTile + iu];
  const double d = tile[static_cast<size_t>(iv1) * kTile + iu1];
  return (1 - tv) * ((1 - tu) * a + tu * b) + tv * ((1 - tu) * c + tu * d);
}

double Terrain::height(double x, double y) const {
  if (!relief_) return 0.0;
  const TerrainParams& p = params_;
  double z = 0;
  if (p.ridge_amplitude_m > 0) {
    const double across = -sin_r_ * x + cos_r_ * y;
    z += p.ridge_amplitude_m * std::cos(2 * M_PI * across / p.ridge_spacing_m);
  }
  if (p.clod_rms_m > 0) {
    // Texel = clod_size / 4; the second tile is 2.371 times coarser, rotated, a third as strong.
    const double t = 4.0 / p.clod_size_m;
    const double ua = x * t, va = y * t;
    const double ub = (rot_b_c_ * x - rot_b_s_ * y) * t / 2.371 + 17.3;
    const double vb = (rot_b_s_ * x + rot_b_c_ * y) * t / 2.371 + 5.9;
    // Unit-RMS tiles, combined to unit RMS: (1 * a + 1/3 * b) / sqrt(1 + 1/9).
    z += p.clod_rms_m * 0.9487 * (tile_height(clod_a_, ua, va) + tile_height(clod_b_, ub, vb) / 3);
  }
  return z;
}

double Terrain::sinkage(double x, double y) const {
  const TerrainParams& p = params_;
  double s = p.sinkage_mean_m;
  if (p.sinkage_std_m > 0) {
    // The tile spans 8 lattice cells; one cell is one patch.
    const double t = kTile / 8.0 / p.sinkage_patch_m;
    s += p.sinkage_std_m * tile_height(soft_, x * t, y * t);
  }
  return std::max(0.0, s);
}

double Terrain::contact(double x, double y, double c, double s, bool sink) const {
  // Mean of five points along the tyre patch.
  const double half = 0.5 * params_.contact_length_m;
  double sum = 0;
  for (int k = -2; k <= 2; ++k) {
    const double a = half * k / 2.0;
    sum += height(x + a * c, y + a * s);
  }
  return sum / 5 - (sink ? sinkage(x, y) : 0.0);
}

PosePerturbation Terrain::vehicle_attitude(double x, double y, double theta) const {
  PosePerturbation p;
  if (flat_) return p;
  const double c = std::cos(theta), s = std::sin(theta);
  const double half = 0.5 * params_.track_m;
  // Body y (left) in the world is (-s, c).
  const double left = contact(x - half * s, y + half * c, c, s, true);
  const double right = contact(x + half * s, y - half * c, c, s, true);
  const double tail = contact(x + params_.tail_x_m * c, y + params_.tail_x_m * s, c, s, false);
  const double axle = 0.5 * (left + right);
  p.dz_m = axle;
  // Roll about body x (forward), positive = left side up.
  p.roll_rad = std::atan2(left - right, params_.track_m);
  // Pitch about body y (left), positive = nose down: the tail standing higher than the axle
  // tips the nose down (tail behind the axle, tail_x < 0).
  p.pitch_rad = std::atan2(tail - axle, -params_.tail_x_m);
  return p;
}

}  // namespace furrow::sim
