// SPDX-License-Identifier: Apache-2.0
#include "sim/render/ground_texture.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/render/simd_internal.hpp"

namespace furrow::sim {
namespace detail {

namespace {
bool cpu_has_avx2() {
#if FURROW_SIM_HAVE_AVX2_KERNELS
  static const bool has = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") != 0;
  }();
  return has;
#else
  return false;
#endif
}
std::atomic<int> g_simd_override{-1};  // -1: use the CPU's best; 0: scalar; 1: AVX2 if present
}  // namespace

bool simd_enabled() {
  const int o = g_simd_override.load(std::memory_order_relaxed);
  return o != 0 && cpu_has_avx2();
}

void set_simd_enabled(bool enabled) {
  g_simd_override.store(enabled ? 1 : 0, std::memory_order_relaxed);
}

std::uint64_t hash64(std::uint64_t a, std::uint64_t b, std::uint64_t c, std::uint64_t d) {
  // splitmix64 finalizer folded over the inputs.
  auto mix = [](std::uint64_t z) {
    z += 0x9e3779b97f4a7c15ULL;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  };
  std::uint64_t h = mix(a);
  h = mix(h ^ b);
  h = mix(h ^ c);
  return mix(h ^ d);
}

namespace {
struct GradientTable {
  std::array<double, 64> gx{}, gy{};
  GradientTable() {
    for (int i = 0; i < 64; ++i) {
      gx[i] = std::cos(2 * M_PI * (i + 0.5) / 64);
      gy[i] = std::sin(2 * M_PI * (i + 0.5) / 64);
    }
  }
};
const GradientTable& gradients() {
  static const GradientTable table;
  return table;
}
inline double fade(double t) { return t * t * t * (t * (t * 6 - 15) + 10); }
inline std::int64_t wrap(std::int64_t i, int period) {
  if (period <= 0) return i;
  const std::int64_t m = i % period;
  return m < 0 ? m + period : m;
}
}  // namespace

double gradient_noise(double x, double y, std::uint64_t seed, int period) {
  const auto& g = gradients();
  const double fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = x - fx, ty = y - fy;
  auto corner = [&](std::int64_t i, std::int64_t j, double dx, double dy) {
    const auto h = hash64(seed, static_cast<std::uint64_t>(wrap(i, period)),
                          static_cast<std::uint64_t>(wrap(j, period))) & 63;
    return g.gx[h] * dx + g.gy[h] * dy;
  };
  const double n00 = corner(ix, iy, tx, ty);
  const double n10 = corner(ix + 1, iy, tx - 1, ty);
  const double n01 = corner(ix, iy + 1, tx, ty - 1);
  const double n11 = corner(ix + 1, iy + 1, tx - 1, ty - 1);
  const double u = fade(tx), v = fade(ty);
  const double a = n00 + u * (n10 - n00);
  const double b = n01 + u * (n11 - n01);
  return 1.41 * (a + v * (b - a));
}

double fractal_noise(double x, double y, std::uint64_t seed, int octaves, double gain) {
  double sum = 0, amp = 1, norm = 0, scale = 1;
  for (int o = 0; o < octaves; ++o) {
    sum += amp * gradient_noise(x * scale, y * scale, hash64(seed, 0x0c7a, o));
    norm += amp;
    amp *= gain;
    scale *= 2;
  }
  return sum / norm;
}

void PeriodicMip::build(const cv::Mat& tile_u8) {
  assert(tile_u8.type() == CV_8UC1 && tile_u8.rows == tile_u8.cols);
  data_.clear();
  size_.clear();
  cv::Mat level = tile_u8;
  while (true) {
    const int n = level.rows;
    std::vector<std::uint8_t> padded(static_cast<size_t>(n + 1) * (n + 1));
    for (int y = 0; y <= n; ++y) {
      const std::uint8_t* src = level.ptr<std::uint8_t>(y % n);
      std::uint8_t* dst = padded.data() + static_cast<size_t>(y) * (n + 1);
      std::copy(src, src + n, dst);
      dst[n] = src[0];
    }
    data_.push_back(std::move(padded));
    size_.push_back(n);
    if (n == 1) break;
    cv::Mat next(n / 2, n / 2, CV_8UC1);
    for (int y = 0; y < n / 2; ++y) {
      const std::uint8_t* a = level.ptr<std::uint8_t>(2 * y);
      const std::uint8_t* b = level.ptr<std::uint8_t>(2 * y + 1);
      std::uint8_t* d = next.ptr<std::uint8_t>(y);
      for (int x = 0; x < n / 2; ++x)
        d[x] = static_cast<std::uint8_t>((a[2 * x] + a[2 * x + 1] + b[2 * x] + b[2 * x + 1] + 2) >> 2);
    }
    level = next;
  }
}

float PeriodicMip::bilinear(int level, double u, double v) const {
  const int n = size_[level];
  const double fu = std::floor(u), fv = std::floor(v);
  const int x0 = static_cast<int>(wrap(static_cast<std::int64_t>(fu), n));
  const int y0 = static_cast<int>(wrap(static_cast<std::int64_t>(fv), n));
  const double tx = u - fu, ty = v - fv;
  const std::uint8_t* p = data_[level].data() + static_cast<size_t>(y0) * (n + 1) + x0;
  const double top = p[0] + tx * (p[1] - p[0]);
  const double bot = p[n + 1] + tx * (p[n + 2] - p[n + 1]);
  return static_cast<float>(top + ty * (bot - top));
}

}  // namespace detail

using detail::hash64;
using detail::hash_unit;
using detail::gradients;
using detail::fade;

float GroundTexture::sample_point(double x, double y, double footprint_m) const {
  const float zero = 0.0f;
  GroundBatch b;
  b.origin = {x, y};
  b.dx = &zero;
  b.dy = &zero;
  b.constant_footprint = static_cast<float>(footprint_m);
  b.count = 1;
  float out = 0;
  sample(b, &out);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Procedural soil.

namespace {

// Adds `value(dx, dy)` (dx, dy from the feature centre, texels) times an anti-aliased disc
// coverage to a periodic float tile.
template <typename F>
void splat_disc(cv::Mat& tile, double cx, double cy, double radius, F value) {
  const int n = tile.rows;
  const int r = static_cast<int>(std::ceil(radius + 1));
  const int x0 = static_cast<int>(std::floor(cx)), y0 = static_cast<int>(std::floor(cy));
  for (int y = y0 - r; y <= y0 + r; ++y) {
    float* row = tile.ptr<float>(((y % n) + n) % n);
    for (int x = x0 - r; x <= x0 + r; ++x) {
      const double dx = x - cx, dy = y - cy;
      const double d = std::sqrt(dx * dx + dy * dy);
      const double cover = std::clamp(radius - d + 0.5, 0.0, 1.0);
      if (cover <= 0) continue;
      row[((x % n) + n) % n] += static_cast<float>(cover * value(dx, dy, d));
    }
  }
}

// Thin bright segment (straw or a grass blade) from (x0, y0) along angle a, anti-aliased.
void splat_segment(cv::Mat& tile, double x0, double y0, double angle, double length, double width,
                   double value) {
  const int n = tile.rows;
  const double ux = std::cos(angle), uy = std::sin(angle);
  const double x1 = x0 + ux * length, y1 = y0 + uy * length;
  const int bx0 = static_cast<int>(std::floor(std::min(x0, x1) - width - 1));
  const int bx1 = static_cast<int>(std::ceil(std::max(x0, x1) + width + 1));
  const int by0 = static_cast<int>(std::floor(std::min(y0, y1) - width - 1));
  const int by1 = static_cast<int>(std::ceil(std::max(y0, y1) + width + 1));
  for (int y = by0; y <= by1; ++y) {
    float* row = tile.ptr<float>(((y % n) + n) % n);
    for (int x = bx0; x <= bx1; ++x) {
      const double px = x - x0, py = y - y0;
      const double t = std::clamp(px * ux + py * uy, 0.0, length);
      const double ex = px - t * ux, ey = py - t * uy;
      const double d = std::sqrt(ex * ex + ey * ey);
      const double cover = std::clamp(0.5 * width - d + 0.5, 0.0, 1.0);
      // Straw is brighter in the middle of its length (rounded stalk catching the light).
      const double along = 0.75 + 0.25 * std::sin(M_PI * t / std::max(length, 1e-9));
      if (cover > 0) row[((x % n) + n) % n] += static_cast<float>(cover * value * along);
    }
  }
}

// Periodic fractal noise over a tile: wavelengths `wavelengths` (texels), amplitudes `amps`.
// Same function as detail::gradient_noise with a period, with the lattice hashed once.
void add_noise(cv::Mat& tile, std::uint64_t seed, const std::vector<double>& wavelengths,
               const std::vector<double>& amps) {
  const int n = tile.rows;
  const auto& g = gradients();
  for (size_t o = 0; o < wavelengths.size(); ++o) {
    const int period = std::max(1, static_cast<int>(std::lround(n / wavelengths[o])));
    const double scale = static_cast<double>(period) / n;  // exact period over the tile
    const std::uint64_t s = hash64(seed, 0x401, o);
    std::vector<std::uint8_t> lattice(static_cast<size_t>(period) * period);
    for (int j = 0; j < period; ++j)
      for (int i = 0; i < period; ++i) lattice[j * period + i] = hash64(s, i, j) & 63;
    for (int y = 0; y < n; ++y) {
      float* row = tile.ptr<float>(y);
      const double py = y * scale;
      const int iy = static_cast<int>(py);
      const double ty = py - iy;
      const int j0 = iy % period, j1 = (iy + 1) % period;
      const double v = fade(ty);
      for (int x = 0; x < n; ++x) {
        const double px = x * scale;
        const int ix = static_cast<int>(px);
        const double tx = px - ix;
        const int i0 = ix % period, i1 = (ix + 1) % period;
        auto dot = [&](int i, int j, double dx, double dy) {
          const int h = lattice[j * period + i];
          return g.gx[h] * dx + g.gy[h] * dy;
        };
        const double u = fade(tx);
        const double a = dot(i0, j0, tx, ty) + u * (dot(i1, j0, tx - 1, ty) - dot(i0, j0, tx, ty));
        const double b = dot(i0, j1, tx, ty - 1) + u * (dot(i1, j1, tx - 1, ty - 1) - dot(i0, j1, tx, ty - 1));
        row[x] += static_cast<float>(amps[o] * 1.41 * (a + v * (b - a)));
      }
    }
  }
}

// Light on the ground (unit vector towards the sun) used to shade tile relief.
constexpr double kLx = -0.45, kLy = -0.35, kLz = 0.82;

// Domed grain or stone: brightness relative to flat ground under the same light.
double dome_shade(double dx, double dy, double d, double radius) {
  const double h2 = std::max(0.0, 1.0 - (d * d) / (radius * radius));
  const double nz = std::sqrt(h2);
  const double nx = dx / radius, ny = dy / radius;
  const double lambert = std::max(0.0, nx * kLx + ny * kLy + nz * kLz);
  return lambert / kLz - 1.0;  // 0 on a flat top, negative on the shadowed side
}

struct Quantized {
  cv::Mat u8;
  float gain = 0;  // albedo per unit of (u8 - 128)
};

// Zero-mean float tile -> 8 bits around 128 with +-4.5 sigma range.
Quantized quantize(const cv::Mat& tile) {
  cv::Scalar mean, stddev;
  cv::meanStdDev(tile, mean, stddev);
  const double s = std::max(1e-9, 4.5 * stddev[0] / 127.0);
  Quantized q;
  tile.convertTo(q.u8, CV_8U, 1.0 / s, 128.0 - mean[0] / s);
  q.gain = static_cast<float>(s);
  return q;
}

// Fine layer: grain noise, grit, pores and straw (soil) or blades (cut grass). Albedo units.
cv::Mat make_fine_tile(const ProceduralTextureParams& p, int n) {
  cv::Mat t(n, n, CV_32F, cv::Scalar(0));
  const std::uint64_t seed = hash64(p.seed, 0xF1E);
  std::uint64_t k = 0;
  auto rnd = [&]() { return hash_unit(hash64(seed, ++k)); };
  if (p.surface == SurfaceKind::kSoil) {
    add_noise(t, seed, {3, 6, 12, 24}, {0.030, 0.040, 0.045, 0.040});
    const int grains = static_cast<int>(p.stone_density * n * n / 90.0);
    for (int i = 0; i < grains; ++i) {
      const double cx = rnd() * n, cy = rnd() * n, r = 0.7 + 2.0 * rnd() * rnd();
      const double albedo = (rnd() < 0.3 ? -0.10 : 0.12) * (0.5 + rnd());  // pores and grit
      splat_disc(t, cx, cy, r, [&](double dx, double dy, double d) {
        return albedo + 0.30 * dome_shade(dx, dy, d, r + 0.5);
      });
    }
    const int straws = static_cast<int>(p.straw_density * n * n / 9000.0);
    for (int i = 0; i < straws; ++i) {
      splat_segment(t, rnd() * n, rnd() * n, rnd() * 2 * M_PI, 12 + 50 * rnd(), 0.8 + 1.2 * rnd(),
                    0.25 + 0.2 * rnd());
    }
  } else {
    add_noise(t, seed, {2, 4, 8}, {0.010, 0.010, 0.006});
    const int blades = n * n / 12;
    for (int i = 0; i < blades; ++i) {
      // Mown blades: short, thin, both slightly lighter and darker than the mean.
      splat_segment(t, rnd() * n, rnd() * n, rnd() * 2 * M_PI, 2 + 5 * rnd(), 0.6 + 0.4 * rnd(),
                    (rnd() - 0.45) * 0.05);
    }
  }
  return t;
}

// Clod layer: Worley-cell clods with shaded relief and dark crevices, larger stones.
cv::Mat make_clod_tile(const ProceduralTextureParams& p, int n) {
  cv::Mat t(n, n, CV_32F, cv::Scalar(0));
  const std::uint64_t seed = hash64(p.seed, 0xC10D);
  std::uint64_t k = 0;
  auto rnd = [&]() { return hash_unit(hash64(seed, ++k)); };
  if (p.surface == SurfaceKind::kCutGrass) {
    add_noise(t, seed, {64, 128, 256}, {0.010, 0.012, 0.012});
    return t;
  }
  // Clod relief (height map), then Lambert shading by finite differences.
  const int cell = 16, cells = n / cell;
  std::vector<double> fx(cells * cells), fy(cells * cells), fh(cells * cells);
  for (int i = 0; i < cells * cells; ++i) {
    fx[i] = rnd();
    fy[i] = rnd();
    fh[i] = (0.4 + 0.6 * rnd()) * p.clod_density;
  }
  cv::Mat height(n, n, CV_32F), crevice(n, n, CV_32F);
  for (int y = 0; y < n; ++y) {
    for (int x = 0; x < n; ++x) {
      const int cx = x / cell, cy = y / cell;
      double f1 = 1e9, f2 = 1e9, h1 = 0;
      for (int j = -1; j <= 1; ++j) {
        for (int i = -1; i <= 1; ++i) {
          const int gx = cx + i, gy = cy + j;
          const int wx = (gx + cells) % cells, wy = (gy + cells) % cells;
          const int id = wy * cells + wx;
          const double px = (gx + fx[id]) * cell, py = (gy + fy[id]) * cell;
          const double d = (x - px) * (x - px) + (y - py) * (y - py);
          if (d < f1) {
            f2 = f1;
            f1 = d;
            h1 = fh[id];
          } else if (d < f2) {
            f2 = d;
          }
        }
      }
      f1 = std::sqrt(f1);
      f2 = std::sqrt(f2);
      const double edge = (f2 - f1) / cell;  // 0 on a crevice
      height.at<float>(y, x) = static_cast<float>(h1 * cell * 0.6 * std::sqrt(std::min(edge, 1.0)));
      crevice.at<float>(y, x) = static_cast<float>(std::exp(-edge * 9.0));
    }
  }
  cv::Mat relief(n, n, CV_32F, cv::Scalar(0));
  add_noise(relief, seed ^ 0x5eed, {8, 16}, {1.5, 2.5});
  height += relief;
  for (int y = 0; y < n; ++y) {
    const float* up = height.ptr<float>((y + n - 1) % n);
    const float* dn = height.ptr<float>((y + 1) % n);
    const float* row = height.ptr<float>(y);
    float* out = t.ptr<float>(y);
    const float* cr = crevice.ptr<float>(y);
    for (int x = 0; x < n; ++x) {
      const double hx = 0.5 * (row[(x + 1) % n] - row[(x + n - 1) % n]);
      const double hy = 0.5 * (dn[x] - up[x]);
      const double norm = std::sqrt(hx * hx + hy * hy + 1.0);
      const double lambert = std::max(0.0, (-hx * kLx - hy * kLy + kLz) / norm);
      out[x] = static_cast<float>(0.16 * (lambert / kLz - 1.0) - 0.07 * p.clod_density * cr[x]);
    }
  }
  add_noise(t, seed, {32, 64, 128}, {0.030, 0.035, 0.035});
  const int stones = static_cast<int>(p.stone_density * n * n / 5000.0);
  for (int i = 0; i < stones; ++i) {
    const double cx = rnd() * n, cy = rnd() * n, r = 1.5 + 4.0 * rnd() * rnd();
    const double albedo = 0.10 + 0.18 * rnd();
    splat_disc(t, cx, cy, r, [&](double dx, double dy, double d) {
      return albedo + 0.35 * dome_shade(dx, dy, d, r + 0.5);
    });
  }
  return t;
}

// Field layer: moisture and organic-matter patches, relative albedo change.
cv::Mat make_field_tile(const ProceduralTextureParams& p, int n) {
  cv::Mat t(n, n, CV_32F, cv::Scalar(0));
  const double a = p.surface == SurfaceKind::kSoil ? 1.0 : 0.4;
  add_noise(t, hash64(p.seed, 0xF1E1D), {128, 64, 32, 16, 8},
            {0.10 * a, 0.08 * a, 0.05 * a, 0.03 * a, 0.02 * a});
  return t;
}

}  // namespace

ProceduralGroundTexture::ProceduralGroundTexture(const ProceduralTextureParams& params)
    : params_(params) {
  assert(params.tile_size >= 64 && (params.tile_size & (params.tile_size - 1)) == 0);
  assert(params.texel_size_m > 0);
  const bool soil = params.surface == SurfaceKind::kSoil;
  mean_ = static_cast<float>(params.mean_albedo > 0 ? params.mean_albedo : (soil ? 0.36 : 0.30));
  const int n = params.tile_size;
  struct Spec {
    cv::Mat tile;
    double scale;
    double gain_factor;
  };
  // Scales relative to the finest texel; chosen irrational to each other so no common period.
  std::vector<Spec> specs = {
      {make_fine_tile(params, n), 1.0, 1.0},
      {make_clod_tile(params, n), 2.371, 1.0},
      {make_field_tile(params, std::max(64, n / 2)), 61.3, mean_},
  };
  for (size_t i = 0; i < specs.size(); ++i) {
    Layer layer;
    const Quantized q = quantize(specs[i].tile);
    layer.tile.build(q.u8);
    layer.texel_m = params.texel_size_m * specs[i].scale;
    const std::uint64_t h = hash64(params.seed, 0x1A7E5, i);
    const double angle = 2 * M_PI * hash_unit(h);
    layer.cos_a = std::cos(angle);
    layer.sin_a = std::sin(angle);
    layer.offset_u = hash_unit(hash64(h, 1)) * layer.tile.size(0);
    layer.offset_v = hash_unit(hash64(h, 2)) * layer.tile.size(0);
    layer.gain = static_cast<float>(q.gain * specs[i].gain_factor * params.contrast);
    layers_.push_back(std::move(layer));
  }
}

// ---------------------------------------------------------------------------------------------
// Tile lookup kernels (constant footprint). Coordinates are fixed point, 8 fractional bits; the
// bilinear weights are integers, so the scalar and the AVX2 version agree bit for bit.

namespace {

struct MipView {
  const std::uint8_t* data;  // (n + 1) x (n + 1) bytes, wrapped
  int mask;                  // n - 1
  int bits;                  // log2 n
};
struct LayerAffine {
  float f00, f01, f10, f11, fu, fv;  // fixed-point tile coordinates = f * (dx, dy) + (fu, fv)
};

int level_bits(int n) {
  int b = 0;
  while ((1 << b) < n) ++b;
  return b;
}

// Tile value - 128 at fixed-point (iu, iv), times 2^16.
inline int bilinear_fixed(const MipView& m, int iu, int iv) {
  const int x0 = (iu >> 8) & m.mask, y0 = (iv >> 8) & m.mask;
  const int tx = iu & 255, ty = iv & 255;
  const int stride = m.mask + 2;
  const std::uint8_t* p = m.data + y0 * stride + x0;
  const int top = (p[0] << 8) + (p[1] - p[0]) * tx;
  const int bot = (p[stride] << 8) + (p[stride + 1] - p[stride]) * tx;
  return (top << 8) + (bot - top) * ty - (128 << 16);
}

// Texel i and its right neighbour, and the two below, as the bytes of one word.
inline int texel_quad(const MipView& m, int i) {
  std::uint16_t top, bot;
  std::memcpy(&top, m.data + i, 2);
  std::memcpy(&bot, m.data + i + m.mask + 2, 2);
  return static_cast<int>(top | (static_cast<std::uint32_t>(bot) << 16));
}

inline int floor_to_int(float u) {
  int i = static_cast<int>(u);
  i -= u < static_cast<float>(i);
  return i;
}

void lookup_scalar(const MipView& m, const int* iu, const int* iv, int begin, int end, float gain,
                   float* out) {
  for (int k = begin; k < end; ++k)
    out[k] += gain * static_cast<float>(bilinear_fixed(m, iu[k], iv[k]));
}

void sample_row_scalar(const MipView& m, const LayerAffine& a, const float* dx, const float* dy,
                       int begin, int end, float gain, float* out) {
  for (int k = begin; k < end; ++k) {
    const int ui = floor_to_int(a.f00 * dx[k] + a.f01 * dy[k] + a.fu);
    const int vi = floor_to_int(a.f10 * dx[k] + a.f11 * dy[k] + a.fv);
    out[k] += gain * static_cast<float>(bilinear_fixed(m, ui, vi));
  }
}

// Samples begin..samples-1 of sample_strided_avx2 (sample k at point min(k * stride, count - 1),
// added to out[k]); the same values as the coordinates + lookup_scalar path of sample_layer.
void sample_strided_scalar(const MipView& m, const LayerAffine& a, const float* dx,
                           const float* dy, int stride, int count, int begin, int samples,
                           float gain, float* out) {
  for (int k = begin; k < samples; ++k) {
    const int i = std::min(k * stride, count - 1);
    const int ui = floor_to_int(a.f00 * dx[i] + a.f01 * dy[i] + a.fu);
    const int vi = floor_to_int(a.f10 * dx[i] + a.f11 * dy[i] + a.fv);
    out[k] += gain * static_cast<float>(bilinear_fixed(m, ui, vi));
  }
}

void fill_scalar(float* a, int count, float value) {
  for (int i = 0; i < count; ++i) a[i] = value;
}

void clamp01_scalar(float* a, int count) {
  for (int i = 0; i < count; ++i) a[i] = std::clamp(a[i], 0.0f, 1.0f);
}

#if FURROW_SIM_HAVE_AVX2_KERNELS
// Eight lookups: one 2 x 2 neighbourhood word each, from two 16-bit loads (one by one: faster
// than vpgatherdd on the CPU measured), weights by pmaddwd. All partial results are integers below
// 2^24, exact in float, so the float tail equals the integer formula.
FURROW_SIM_AVX2 inline __m256 bilinear8(const MipView& m, __m256i ui, __m256i vi) {
  const __m256i mask = _mm256_set1_epi32(m.mask);
  const __m256i lo8 = _mm256_set1_epi32(255);
  const __m256i x0 = _mm256_and_si256(_mm256_srai_epi32(ui, 8), mask);
  const __m256i y0 = _mm256_and_si256(_mm256_srai_epi32(vi, 8), mask);
  const __m256i tx = _mm256_and_si256(ui, lo8), ty = _mm256_and_si256(vi, lo8);
  const __m256i idx =
      _mm256_add_epi32(_mm256_add_epi32(_mm256_sll_epi32(y0, _mm_cvtsi32_si128(m.bits)), y0), x0);
  alignas(32) std::int32_t ix[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(ix), idx);
  const __m256i g = _mm256_setr_epi32(
      texel_quad(m, ix[0]), texel_quad(m, ix[1]), texel_quad(m, ix[2]), texel_quad(m, ix[3]),
      texel_quad(m, ix[4]), texel_quad(m, ix[5]), texel_quad(m, ix[6]), texel_quad(m, ix[7]));
  // Bytes 0, 1 (top pair) and 2, 3 (bottom pair) of each lane to 16-bit words.
  const __m256i top_pair =
      _mm256_setr_epi8(0, -1, 1, -1, 4, -1, 5, -1, 8, -1, 9, -1, 12, -1, 13, -1, 0, -1, 1, -1, 4,
                       -1, 5, -1, 8, -1, 9, -1, 12, -1, 13, -1);
  const __m256i bot_pair =
      _mm256_setr_epi8(2, -1, 3, -1, 6, -1, 7, -1, 10, -1, 11, -1, 14, -1, 15, -1, 2, -1, 3, -1, 6,
                       -1, 7, -1, 10, -1, 11, -1, 14, -1, 15, -1);
  const __m256i c256 = _mm256_set1_epi32(256);
  const __m256i wx = _mm256_or_si256(_mm256_sub_epi32(c256, tx), _mm256_slli_epi32(tx, 16));
  const __m256i top = _mm256_madd_epi16(_mm256_shuffle_epi8(g, top_pair), wx);
  const __m256i bot = _mm256_madd_epi16(_mm256_shuffle_epi8(g, bot_pair), wx);
  const __m256 val = _mm256_add_ps(
      _mm256_mul_ps(_mm256_cvtepi32_ps(top), _mm256_cvtepi32_ps(_mm256_sub_epi32(c256, ty))),
      _mm256_mul_ps(_mm256_cvtepi32_ps(bot), _mm256_cvtepi32_ps(ty)));
  return _mm256_sub_ps(val, _mm256_set1_ps(static_cast<float>(128 << 16)));
}

// Sample k at point min(k * stride, count - 1), added to out[k].
FURROW_SIM_AVX2 void sample_strided_avx2(const MipView& m, const LayerAffine& a, const float* dx,
                                         const float* dy, int stride, int count, int samples,
                                         float gain, float* out) {
  const __m256 f00 = _mm256_set1_ps(a.f00), f01 = _mm256_set1_ps(a.f01), fu = _mm256_set1_ps(a.fu);
  const __m256 f10 = _mm256_set1_ps(a.f10), f11 = _mm256_set1_ps(a.f11), fv = _mm256_set1_ps(a.fv);
  const __m256 g = _mm256_set1_ps(gain);
  int k = 0;
  // Points k * stride, all below count - 1 (the clamped last sample goes to the scalar tail).
  for (; k + 8 <= samples && (k + 7) * stride + (stride == 2 ? 1 : 0) < count; k += 8) {
    const int i = k * stride;
    __m256 x, y;
    if (stride == 2) {
      // Even elements of 16 consecutive points.
      const __m256 x0 = _mm256_loadu_ps(dx + i), x1 = _mm256_loadu_ps(dx + i + 8);
      const __m256 y0 = _mm256_loadu_ps(dy + i), y1 = _mm256_loadu_ps(dy + i + 8);
      x = _mm256_castpd_ps(
          _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(x0, x1, 0x88)), 0xd8));
      y = _mm256_castpd_ps(
          _mm256_permute4x64_pd(_mm256_castps_pd(_mm256_shuffle_ps(y0, y1, 0x88)), 0xd8));
    } else {
      const int s = stride;
      x = _mm256_setr_ps(dx[i], dx[i + s], dx[i + 2 * s], dx[i + 3 * s], dx[i + 4 * s],
                         dx[i + 5 * s], dx[i + 6 * s], dx[i + 7 * s]);
      y = _mm256_setr_ps(dy[i], dy[i + s], dy[i + 2 * s], dy[i + 3 * s], dy[i + 4 * s],
                         dy[i + 5 * s], dy[i + 6 * s], dy[i + 7 * s]);
    }
    const __m256 u = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(f00, x), _mm256_mul_ps(f01, y)), fu);
    const __m256 v = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(f10, x), _mm256_mul_ps(f11, y)), fv);
    const __m256 val = bilinear8(m, _mm256_cvtps_epi32(_mm256_floor_ps(u)),
                                 _mm256_cvtps_epi32(_mm256_floor_ps(v)));
    _mm256_storeu_ps(out + k, _mm256_add_ps(_mm256_loadu_ps(out + k), _mm256_mul_ps(g, val)));
  }
  sample_strided_scalar(m, a, dx, dy, stride, count, k, samples, gain, out);
}

FURROW_SIM_AVX2 void sample_row_avx2(const MipView& m, const LayerAffine& a, const float* dx,
                                     const float* dy, int count, float gain, float* out) {
  const __m256 f00 = _mm256_set1_ps(a.f00), f01 = _mm256_set1_ps(a.f01), fu = _mm256_set1_ps(a.fu);
  const __m256 f10 = _mm256_set1_ps(a.f10), f11 = _mm256_set1_ps(a.f11), fv = _mm256_set1_ps(a.fv);
  const __m256 g = _mm256_set1_ps(gain);
  int k = 0;
  for (; k + 8 <= count; k += 8) {
    const __m256 x = _mm256_loadu_ps(dx + k), y = _mm256_loadu_ps(dy + k);
    const __m256 u = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(f00, x), _mm256_mul_ps(f01, y)), fu);
    const __m256 v = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(f10, x), _mm256_mul_ps(f11, y)), fv);
    const __m256 val = bilinear8(m, _mm256_cvtps_epi32(_mm256_floor_ps(u)),
                                 _mm256_cvtps_epi32(_mm256_floor_ps(v)));
    _mm256_storeu_ps(out + k, _mm256_add_ps(_mm256_loadu_ps(out + k), _mm256_mul_ps(g, val)));
  }
  sample_row_scalar(m, a, dx, dy, k, count, gain, out);
}

// Stride-2 linear interpolation of `value` (samples at 0, 2, 4, ...) added to acc; returns the
// first segment not done. Same arithmetic as the scalar loop: v0 + dv * 0 and v0 + dv * 1.
FURROW_SIM_AVX2 int interpolate_stride2_avx2(const float* value, int samples, int count,
                                             float* acc) {
  const __m256 half = _mm256_set1_ps(0.5f), zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  int k = 0;
  // Segment k covers acc[2k], acc[2k + 1] and needs value[k + 1]; all full while 2k + 2 <= count
  // - 1.
  for (; k + 8 < samples && 2 * (k + 8) <= count - 1; k += 8) {
    const __m256 v0 = _mm256_loadu_ps(value + k), v1 = _mm256_loadu_ps(value + k + 1);
    const __m256 dv = _mm256_mul_ps(_mm256_sub_ps(v1, v0), half);
    const __m256 e0 = _mm256_add_ps(v0, _mm256_mul_ps(dv, zero));
    const __m256 e1 = _mm256_add_ps(v0, _mm256_mul_ps(dv, one));
    const __m256 lo = _mm256_unpacklo_ps(e0, e1), hi = _mm256_unpackhi_ps(e0, e1);
    float* o = acc + 2 * k;
    _mm256_storeu_ps(o, _mm256_add_ps(_mm256_loadu_ps(o), _mm256_permute2f128_ps(lo, hi, 0x20)));
    _mm256_storeu_ps(o + 8,
                     _mm256_add_ps(_mm256_loadu_ps(o + 8), _mm256_permute2f128_ps(lo, hi, 0x31)));
  }
  return k;
}

// Stride >= 8 (a multiple of 8): per full segment, acc[i0 + t] += v0 + dv * t.
FURROW_SIM_AVX2 int interpolate_wide_avx2(const float* value, int samples, int count, int stride,
                                          float* acc) {
  const __m256 ramp0 = _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7), eight = _mm256_set1_ps(8.0f);
  const float inv_stride = 1.0f / static_cast<float>(stride);
  int k = 0;
  for (; k + 1 < samples && (k + 1) * stride <= count - 1; ++k) {
    const float v0f = value[k];
    const __m256 v0 = _mm256_set1_ps(v0f), dv = _mm256_set1_ps((value[k + 1] - v0f) * inv_stride);
    float* o = acc + k * stride;
    __m256 t = ramp0;
    for (int i = 0; i < stride; i += 8) {
      _mm256_storeu_ps(
          o + i, _mm256_add_ps(_mm256_loadu_ps(o + i), _mm256_add_ps(v0, _mm256_mul_ps(dv, t))));
      t = _mm256_add_ps(t, eight);  // exact: small integers
    }
  }
  return k;
}

FURROW_SIM_AVX2 void fill_avx2(float* a, int count, float value) {
  const __m256 v = _mm256_set1_ps(value);
  int i = 0;
  for (; i + 8 <= count; i += 8) _mm256_storeu_ps(a + i, v);
  fill_scalar(a + i, count - i, value);
}

// std::clamp(a, 0, 1): max_ps(0, a) is (a < 0 ? 0 : a), min_ps(1, .) is (1 < . ? 1 : .).
FURROW_SIM_AVX2 void clamp01_avx2(float* a, int count) {
  const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
  int i = 0;
  for (; i + 8 <= count; i += 8)
    _mm256_storeu_ps(a + i, _mm256_min_ps(one, _mm256_max_ps(zero, _mm256_loadu_ps(a + i))));
  clamp01_scalar(a + i, count - i);
}
#else
// No AVX2 kernels with this compiler (cpu_has_avx2() is false, so these are not called today):
// each one does its scalar twin's work, so a change to the dispatch cannot produce garbage.
void sample_strided_avx2(const MipView& m, const LayerAffine& a, const float* dx, const float* dy,
                         int stride, int count, int samples, float gain, float* out) {
  sample_strided_scalar(m, a, dx, dy, stride, count, 0, samples, gain, out);
}
void sample_row_avx2(const MipView& m, const LayerAffine& a, const float* dx, const float* dy,
                     int count, float gain, float* out) {
  sample_row_scalar(m, a, dx, dy, 0, count, gain, out);
}
// These return the first segment they did not do: 0 leaves every segment to the scalar loop of
// sample_layer, which runs after them.
int interpolate_stride2_avx2(const float*, int, int, float*) { return 0; }
int interpolate_wide_avx2(const float*, int, int, int, float*) { return 0; }
void fill_avx2(float* a, int count, float value) { fill_scalar(a, count, value); }
void clamp01_avx2(float* a, int count) { clamp01_scalar(a, count); }
#endif

}  // namespace

void ProceduralGroundTexture::sample(const GroundBatch& b, float* albedo) const {
  const bool use_simd = detail::simd_enabled();
  if (use_simd) {
    fill_avx2(albedo, b.count, mean_);
  } else {
    fill_scalar(albedo, b.count, mean_);
  }
  for (const Layer& layer : layers_) sample_layer(layer, b, albedo);
  if (use_simd) {
    clamp01_avx2(albedo, b.count);
  } else {
    clamp01_scalar(albedo, b.count);
  }
}

void ProceduralGroundTexture::sample_layer(const Layer& layer, const GroundBatch& b,
                                           float* acc) const {
  const int max_level = layer.tile.levels() - 1;
  // Tile coordinates (level 0 texels) = R * ground / texel + offset.
  const double cu0 = (layer.cos_a * b.origin.x() - layer.sin_a * b.origin.y()) / layer.texel_m +
                     layer.offset_u;
  const double cv0 = (layer.sin_a * b.origin.x() + layer.cos_a * b.origin.y()) / layer.texel_m +
                     layer.offset_v;
  const double a00 = layer.cos_a / layer.texel_m, a01 = -layer.sin_a / layer.texel_m;
  const double a10 = layer.sin_a / layer.texel_m, a11 = layer.cos_a / layer.texel_m;

  if (b.footprint == nullptr) {
    // One footprint for the batch: one or two mip levels, integer bilinear, no per-point logs.
    const double lambda = std::log2(std::max(1e-12, static_cast<double>(b.constant_footprint)) / layer.texel_m);
    int l0 = 0;
    float w1 = 0;  // weight of level l0 + 1
    if (lambda > 0) {
      l0 = std::min(static_cast<int>(std::floor(lambda)), max_level);
      w1 = static_cast<float>(lambda - l0);
      if (l0 == max_level || w1 < 0.05f) w1 = 0;
      if (w1 > 0.95f) {
        l0 = std::min(l0 + 1, max_level);
        w1 = 0;
      }
    }
    // Layers coarser than the point spacing: every `stride` points, linear in between.
    int stride = 1;
    if (b.smooth_row) {
      const double texels_per_point = std::ldexp(layer.texel_m, l0) / std::max(1e-12, static_cast<double>(b.constant_footprint));
      while (stride < 16 && 2 * stride <= texels_per_point) stride *= 2;
    }
    const int samples = stride == 1 ? b.count : (b.count - 1 + stride - 1) / stride + 1;
    thread_local std::vector<int> iu, iv;
    thread_local std::vector<float> value;
    const bool use_simd = detail::simd_enabled();
    // Point of sample k.
    auto index = [&](int k) { return std::min(k * stride, b.count - 1); };
    if (stride > 1) {
      if (!use_simd) {
        iu.resize(samples);
        iv.resize(samples);
      }
      value.assign(samples, 0.0f);
    }
    for (int level = l0; level <= l0 + (w1 > 0 ? 1 : 0); ++level) {
      const float weight = level == l0 ? 1.0f - w1 : w1;
      const int n = layer.tile.size(level);
      const int mask = n - 1;
      const double s = std::ldexp(1.0, -level);
      // Level texel centres: u_l = u_0 * s + (s / 2 - 1 / 2). Constant part reduced mod n.
      double cu = cu0 * s + 0.5 * s - 0.5, cv = cv0 * s + 0.5 * s - 0.5;
      cu -= std::floor(cu / n) * n;
      cv -= std::floor(cv / n) * n;
      const float f00 = static_cast<float>(a00 * s * 256), f01 = static_cast<float>(a01 * s * 256);
      const float f10 = static_cast<float>(a10 * s * 256), f11 = static_cast<float>(a11 * s * 256);
      const float fu = static_cast<float>(cu * 256), fv = static_cast<float>(cv * 256);
      const float gain = layer.gain * weight * (1.0f / 65536.0f);
      const MipView mip{layer.tile.data(level), mask, level_bits(n)};
      const LayerAffine aff{f00, f01, f10, f11, fu, fv};
      if (stride == 1) {
        // Coordinates and lookup fused, straight into the accumulator.
        if (use_simd) {
          sample_row_avx2(mip, aff, b.dx, b.dy, samples, gain, acc);
        } else {
          sample_row_scalar(mip, aff, b.dx, b.dy, 0, samples, gain, acc);
        }
      } else if (use_simd) {
        sample_strided_avx2(mip, aff, b.dx, b.dy, stride, b.count, samples, gain, value.data());
      } else {
        int* iup = iu.data();
        int* ivp = iv.data();
        for (int k = 0; k < samples; ++k) {
          const int i = index(k);
          const float u = f00 * b.dx[i] + f01 * b.dy[i] + fu;
          const float v = f10 * b.dx[i] + f11 * b.dy[i] + fv;
          int ui = static_cast<int>(u), vi = static_cast<int>(v);
          ui -= u < static_cast<float>(ui);
          vi -= v < static_cast<float>(vi);
          iup[k] = ui;
          ivp[k] = vi;
        }
        lookup_scalar(mip, iup, ivp, 0, samples, gain, value.data());
      }
    }
    if (stride > 1) {
      // Linear between the samples. Full segments divide by a power of two: multiplying by its
      // reciprocal is exact, so this equals the division.
      const float inv_stride = 1.0f / static_cast<float>(stride);
      int k = 0;
      if (use_simd && stride == 2)
        k = interpolate_stride2_avx2(value.data(), samples, b.count, acc);
      if (use_simd && stride % 8 == 0)
        k = interpolate_wide_avx2(value.data(), samples, b.count, stride, acc);
      for (; k + 1 < samples; ++k) {
        const int i0 = index(k), i1 = index(k + 1);
        const float v0 = value[k];
        const float dv = i1 - i0 == stride ? (value[k + 1] - v0) * inv_stride
                                           : (value[k + 1] - v0) / static_cast<float>(i1 - i0);
        for (int i = i0; i < i1; ++i) acc[i] += v0 + dv * static_cast<float>(i - i0);
      }
      acc[b.count - 1] += value[samples - 1];
    }
    return;
  }
  // Per-point footprint (tilted cameras): trilinear between the two nearest levels.
  for (int i = 0; i < b.count; ++i) {
    const double u0 = a00 * b.dx[i] + a01 * b.dy[i] + cu0;
    const double v0 = a10 * b.dx[i] + a11 * b.dy[i] + cv0;
    const double lambda = std::log2(std::max(1e-12, static_cast<double>(b.footprint[i])) / layer.texel_m);
    int l0 = 0;
    double w1 = 0;
    if (lambda > 0) {
      l0 = std::min(static_cast<int>(lambda), max_level);
      w1 = l0 == max_level ? 0.0 : lambda - l0;
    }
    double value = 0;
    for (int k = 0; k < (w1 > 0 ? 2 : 1); ++k) {
      const int level = l0 + k;
      const double s = std::ldexp(1.0, -level);
      const double v = layer.tile.bilinear(level, u0 * s + 0.5 * s - 0.5, v0 * s + 0.5 * s - 0.5);
      value += (k == 0 ? 1.0 - w1 : w1) * v;
    }
    acc[i] += layer.gain * static_cast<float>(value - 128.0);
  }
}

// ---------------------------------------------------------------------------------------------
// Image texture in randomly rotated, offset cells.

namespace {
constexpr int kAngles = 64;
struct AngleTable {
  std::array<double, kAngles> c{}, s{};
  AngleTable() {
    for (int i = 0; i < kAngles; ++i) {
      c[i] = std::cos(2 * M_PI * i / kAngles);
      s[i] = std::sin(2 * M_PI * i / kAngles);
    }
  }
};
const AngleTable& angles() {
  static const AngleTable table;
  return table;
}
}  // namespace

ImageGroundTexture::ImageGroundTexture(const cv::Mat& grey, const ImageTextureParams& params)
    : params_(params) {
  assert(grey.type() == CV_8UC1 && grey.rows >= 64 && grey.cols >= 64);
  cv::Mat level;
  grey.convertTo(level, CV_32F, 1.0 / 255.0);
  mean_ = static_cast<float>(cv::mean(level)[0]);
  levels_.push_back(level);
  while (std::min(level.rows, level.cols) >= 8) {
    cv::Mat next;
    cv::resize(level, next, cv::Size(level.cols / 2, level.rows / 2), 0, 0, cv::INTER_AREA);
    levels_.push_back(next);
    level = next;
  }
  // A cell plus its blend margins, at any rotation, must fit inside the source image.
  const double side = std::min(grey.rows, grey.cols) - 4.0;
  const double cell_texels = side / (std::sqrt(2.0) * (1.0 + 2.0 * params.blend_fraction));
  cell_m_ = cell_texels * params.texel_size_m;
}

std::unique_ptr<ImageGroundTexture> ImageGroundTexture::load(const std::string& path,
                                                             const ImageTextureParams& params,
                                                             std::string* error) {
  const cv::Mat grey = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (grey.empty()) {
    if (error) *error = path + ": cannot read image";
    return nullptr;
  }
  if (grey.rows < 64 || grey.cols < 64) {
    if (error) *error = path + ": texture image must be at least 64 x 64";
    return nullptr;
  }
  return std::make_unique<ImageGroundTexture>(grey, params);
}

float ImageGroundTexture::lookup(int level, double u, double v) const {
  const cv::Mat& img = levels_[level];
  const double s = static_cast<double>(img.cols) / levels_[0].cols;
  const double x = std::clamp((u + 0.5) * s - 0.5, 0.0, img.cols - 1.001);
  const double y = std::clamp((v + 0.5) * s - 0.5, 0.0, img.rows - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double tx = x - x0, ty = y - y0;
  const float* r0 = img.ptr<float>(y0) + x0;
  const float* r1 = img.ptr<float>(y0 + 1) + x0;
  const double top = r0[0] + tx * (r0[1] - r0[0]);
  const double bot = r1[0] + tx * (r1[1] - r1[0]);
  return static_cast<float>(top + ty * (bot - top));
}

float ImageGroundTexture::sample_one(double x, double y, float footprint) const {
  const AngleTable& at = angles();
  const double bf = params_.blend_fraction;
  const double qx = x / cell_m_, qy = y / cell_m_;
  const double fx = std::floor(qx), fy = std::floor(qy);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  const double tx = qx - fx, ty = qy - fy;
  // Cross-fade weights per axis: self, and the neighbour on the near side inside the band.
  auto axis = [bf](double t, double w[2], int n[2]) {
    w[0] = 1;
    w[1] = 0;
    n[0] = 0;
    n[1] = 0;
    if (bf <= 0) return;
    if (t < bf) {
      w[1] = 0.5 - 0.5 * t / bf;
      n[1] = -1;
    } else if (t > 1 - bf) {
      w[1] = 0.5 - 0.5 * (1 - t) / bf;
      n[1] = 1;
    }
    w[0] = 1 - w[1];
  };
  double wx[2], wy[2];
  int nx[2], ny[2];
  axis(tx, wx, nx);
  axis(ty, wy, ny);
  const double lambda = std::log2(std::max(1e-12, static_cast<double>(footprint)) / params_.texel_size_m);
  const int max_level = static_cast<int>(levels_.size()) - 1;
  int l0 = 0;
  double w1 = 0;
  if (lambda > 0) {
    l0 = std::min(static_cast<int>(lambda), max_level);
    w1 = l0 == max_level ? 0.0 : lambda - l0;
  }
  const double usable_w = levels_[0].cols, usable_h = levels_[0].rows;
  double sum = 0, sum_w2 = 0;
  for (int a = 0; a < 2; ++a) {
    for (int c = 0; c < 2; ++c) {
      const double w = wx[a] * wy[c];
      if (w <= 0) continue;
      const std::int64_t cx = ix + nx[a], cy = iy + ny[c];
      const std::uint64_t h = hash64(params_.seed, 0xCE11, static_cast<std::uint64_t>(cx),
                                     static_cast<std::uint64_t>(cy));
      const int k = static_cast<int>(h & (kAngles - 1));
      const bool mirror = (h >> 6) & 1;
      // Source centre of this cell, far enough from the borders for any rotation.
      const double reach = 0.5 * cell_m_ / params_.texel_size_m * (1 + 2 * bf) * std::sqrt(2.0) + 1;
      const double sx = reach + hash_unit(hash64(h, 1)) * std::max(0.0, usable_w - 2 * reach);
      const double sy = reach + hash_unit(hash64(h, 2)) * std::max(0.0, usable_h - 2 * reach);
      double lx = (x - (cx + 0.5) * cell_m_) / params_.texel_size_m;
      const double ly = (y - (cy + 0.5) * cell_m_) / params_.texel_size_m;
      if (mirror) lx = -lx;
      const double u = sx + at.c[k] * lx - at.s[k] * ly;
      const double v = sy + at.s[k] * lx + at.c[k] * ly;
      double value = (1 - w1) * lookup(l0, u, v);
      if (w1 > 0) value += w1 * lookup(l0 + 1, u, v);
      sum += w * (value - mean_);
      sum_w2 += w * w;
    }
  }
  // Variance-preserving blend: cross-fading two unrelated patches keeps the contrast.
  return static_cast<float>(std::clamp(mean_ + sum / std::sqrt(sum_w2), 0.0, 1.0));
}

void ImageGroundTexture::sample(const GroundBatch& b, float* albedo) const {
  for (int i = 0; i < b.count; ++i) {
    const float fp = b.footprint ? b.footprint[i] : b.constant_footprint;
    albedo[i] = sample_one(b.origin.x() + b.dx[i], b.origin.y() + b.dy[i], fp);
  }
}

}  // namespace furrow::sim
