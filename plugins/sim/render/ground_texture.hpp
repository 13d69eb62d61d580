// SPDX-License-Identifier: Apache-2.0
#pragma once
// Ground albedo over the whole field, evaluated lazily at any world point (x, y on z = 0, metres)
// and prefiltered for the footprint of one camera pixel, so a 20 m x 20 m field at 1 mm detail
// never exists as an image.
//
// Two kinds:
//  - ProceduralGroundTexture (default): soil made of three layers (fine grain, grit, straw and
//    pores; clods and stones lit by the sun; field-scale moisture patches). Each layer is a
//    seeded, periodic noise tile with a mip chain, laid on the field at its own scale, rotation
//    and offset. The scales are mutually irrational (x2.371, x61.3), so the sum never repeats;
//    the finest tile alone spans 1.024 m, more than a downward frame. A cut-grass surface
//    (SurfaceKind::kCutGrass) is the low-texture case: low contrast, mostly fine uniform blades.
//  - ImageGroundTexture: a grey photo (e.g. ../shared/data/textures/grass.png) laid in square
//    cells, each with its own random rotation and source offset, blended across cell borders with
//    a variance-preserving cross-fade, so no period shows inside a frame.
//
// Thread safety: construction is not thread-safe; after it, every const method is reentrant.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace furrow::sim {

// Points to sample, given as float offsets from one double-precision origin so that 1 mm detail
// stays exact anywhere on the field.
struct GroundBatch {
  Eigen::Vector2d origin{0.0, 0.0};     // world metres
  const float* dx = nullptr;            // metres from origin, `count` entries
  const float* dy = nullptr;
  const float* footprint = nullptr;     // ground metres across one pixel per point, or null
  float constant_footprint = 0.001f;    // used when `footprint` is null
  int count = 0;
  // Set when the points are consecutive pixels of an image row (a smooth curve, spacing about
  // one footprint): layers much coarser than the footprint may then be sampled every few points
  // and interpolated linearly in between.
  bool smooth_row = false;
};

class GroundTexture {
 public:
  virtual ~GroundTexture() = default;
  // Albedo in [0, 1] at each point of the batch, low-pass filtered to the footprint.
  virtual void sample(const GroundBatch& batch, float* albedo) const = 0;
  // Finest detail of the texture (metres per texel).
  virtual double texel_size() const = 0;
  // One point; convenient, slow.
  float sample_point(double x, double y, double footprint_m) const;
};

enum class SurfaceKind {
  kSoil,      // tilled soil: grain, clods, stones, straw (high texture)
  kCutGrass,  // mown grass: low contrast, fine uniform blades (low texture)
};

struct ProceduralTextureParams {
  std::uint64_t seed = 1;
  double texel_size_m = 0.001;     // finest detail; match the camera's ground resolution
  SurfaceKind surface = SurfaceKind::kSoil;
  double mean_albedo = 0.0;        // 0: the surface's own (soil 0.36, cut grass 0.30)
  double contrast = 1.0;           // scales all albedo variation
  double clod_density = 1.0;       // relative to the default soil
  double stone_density = 1.0;
  double straw_density = 1.0;
  int tile_size = 1024;            // texels per layer tile side, power of two, >= 64
};

namespace detail {
// Seeded integer hashing and noise shared by the renderers (pure functions: same input, same
// output on every platform).
std::uint64_t hash64(std::uint64_t a, std::uint64_t b = 0, std::uint64_t c = 0,
                     std::uint64_t d = 0);
// Uniform in [0, 1) from a hash.
inline double hash_unit(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }
// 2-D gradient noise in about [-1, 1] with unit lattice spacing; periodic with `period` lattice
// cells when period > 0.
double gradient_noise(double x, double y, std::uint64_t seed, int period = 0);
// Sum of `octaves` gradient-noise octaves, base wavelength 1, each octave half the wavelength
// and `gain` times the amplitude; normalized to about [-1, 1].
double fractal_noise(double x, double y, std::uint64_t seed, int octaves, double gain = 0.5);

// Vector kernels: the per-pixel loops of the texture lookup and the renderer have an AVX2 version,
// chosen at run time when the CPU has AVX2, and a portable scalar version. Both give bit-identical
// results (integer bilinear, no FMA contraction, same operation order), so a frame does not depend
// on the machine. set_simd_enabled(false) forces the scalar path (tests compare the two).
bool simd_enabled();
void set_simd_enabled(bool enabled);  // no effect when the CPU lacks AVX2

// Square power-of-two periodic 8-bit tile with a box-filtered mip chain. Each level is stored
// with one wrapped extra row and column so bilinear lookups need no wrap on the +1 neighbour.
class PeriodicMip {
 public:
  void build(const cv::Mat& tile_u8);
  int levels() const { return static_cast<int>(size_.size()); }
  int size(int level) const { return size_[level]; }
  const std::uint8_t* data(int level) const { return data_[level].data(); }
  // Bilinear sample at level `level`; (u, v) in level texels, texel centres on integers.
  float bilinear(int level, double u, double v) const;

 private:
  std::vector<std::vector<std::uint8_t>> data_;
  std::vector<int> size_;
};
}  // namespace detail

class ProceduralGroundTexture final : public GroundTexture {
 public:
  explicit ProceduralGroundTexture(const ProceduralTextureParams& params = {});
  void sample(const GroundBatch& batch, float* albedo) const override;
  double texel_size() const override { return params_.texel_size_m; }
  const ProceduralTextureParams& params() const { return params_; }

 private:
  struct Layer {
    detail::PeriodicMip tile;
    double texel_m = 0;           // ground metres per level-0 texel
    double cos_a = 1, sin_a = 0;  // rotation of the tile on the field
    double offset_u = 0, offset_v = 0;
    float gain = 0;               // albedo per (tile value - 128)
  };
  void sample_layer(const Layer& layer, const GroundBatch& b, float* acc) const;

  ProceduralTextureParams params_;
  float mean_ = 0.36f;
  std::vector<Layer> layers_;  // fine, clods, field
};

struct ImageTextureParams {
  std::uint64_t seed = 1;
  double texel_size_m = 0.001;  // ground metres per source image pixel
  double blend_fraction = 0.15;  // cross-fade band at each cell border, fraction of the cell
};

class ImageGroundTexture final : public GroundTexture {
 public:
  // Precondition: grey is CV_8UC1, at least 64 x 64.
  ImageGroundTexture(const cv::Mat& grey, const ImageTextureParams& params = {});
  // nullptr and a message naming the file when it cannot be read.
  static std::unique_ptr<ImageGroundTexture> load(const std::string& path,
                                                  const ImageTextureParams& params = {},
                                                  std::string* error = nullptr);
  void sample(const GroundBatch& batch, float* albedo) const override;
  double texel_size() const override { return params_.texel_size_m; }
  double cell_size() const { return cell_m_; }

 private:
  float sample_one(double x, double y, float footprint) const;
  float lookup(int level, double u, double v) const;

  ImageTextureParams params_;
  std::vector<cv::Mat> levels_;  // CV_32F, level 0 = source / 255
  float mean_ = 0.5f;
  double cell_m_ = 0;
};

}  // namespace furrow::sim
