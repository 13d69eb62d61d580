// SPDX-License-Identifier: Apache-2.0
#include "vo/real_fft2d.hpp"

#include <cmath>
#include <stdexcept>

#if FURROW_HAVE_FFTW
#include <fftw3.h>

#include <map>
#include <mutex>
#include <utility>
#elif FURROW_HAVE_KISSFFT
#include <kiss_fft.h>
#include <kiss_fftr.h>

#include <algorithm>
#include <string>
#include <vector>
#endif

namespace furrow::vo {
namespace {

// Bins whose cross-power magnitude is below this carry no phase information: set to 0, never 0/0.
constexpr float kTinyMagnitude = 1e-20f;

// (ar + i ai) * conj(br + i bi) / |.|, 0 when the product vanishes.
inline void normalise_complex(float ar, float ai, float br, float bi, float& out_re,
                              float& out_im) {
  const float re = ar * br + ai * bi;
  const float im = ai * br - ar * bi;
  const float m = std::sqrt(re * re + im * im);
  const float inv = m > kTinyMagnitude ? 1.0f / m : 0.0f;
  out_re = re * inv;
  out_im = im * inv;
}

// Cross power of two half spectra in the r2c layout FFTW and KissFFT share (rows x (cols/2 + 1)
// interleaved complex), with the purely real bins (row 0 | rows/2) x (col 0 | cols/2) set to zero.
[[maybe_unused]] void cross_power_half(const float* pa, const float* pb, float* pc, int rows,
                                       int half_cols) {
  const std::size_t n = static_cast<std::size_t>(rows) * half_cols;
  for (std::size_t k = 0; k < n; ++k) {
    normalise_complex(pa[2 * k], pa[2 * k + 1], pb[2 * k], pb[2 * k + 1], pc[2 * k],
                      pc[2 * k + 1]);
  }
  for (int r : {0, rows / 2}) {
    for (int c : {0, half_cols - 1}) {
      const std::size_t k = static_cast<std::size_t>(r) * half_cols + c;
      pc[2 * k] = 0.0f;
      pc[2 * k + 1] = 0.0f;
    }
  }
}

void check_size(cv::Size size) {
  if (size.width <= 0 || size.height <= 0 || size.width % 2 || size.height % 2) {
    throw std::invalid_argument("RealFft2d: size must be positive and even");
  }
}

}  // namespace

#if FURROW_HAVE_FFTW

namespace {

struct Plans {
  fftwf_plan forward = nullptr;
  fftwf_plan inverse = nullptr;
};

// FFTW's planner is not thread-safe; executing a plan on new arrays is. Plans live for the process.
Plans plans_for(cv::Size size) {
  static std::mutex mutex;
  static std::map<std::pair<int, int>, Plans> cache;
  std::lock_guard<std::mutex> lock(mutex);
  Plans& p = cache[{size.height, size.width}];
  if (p.forward == nullptr) {
    const std::size_t real = static_cast<std::size_t>(size.height) * size.width;
    const std::size_t half = static_cast<std::size_t>(size.height) * (size.width / 2 + 1);
    float* r = fftwf_alloc_real(real);
    fftwf_complex* c = fftwf_alloc_complex(half);
    if (r == nullptr || c == nullptr) throw std::bad_alloc();
    // FFTW_ESTIMATE: no timing runs, so the same plan (and the same bits) on every run.
    p.forward = fftwf_plan_dft_r2c_2d(size.height, size.width, r, c, FFTW_ESTIMATE);
    p.inverse = fftwf_plan_dft_c2r_2d(size.height, size.width, c, r, FFTW_ESTIMATE);
    fftwf_free(r);
    fftwf_free(c);
    if (p.forward == nullptr || p.inverse == nullptr) {
      throw std::runtime_error("FFTW could not plan a " + std::to_string(size.width) + "x" +
                               std::to_string(size.height) + " transform");
    }
  }
  return p;
}

struct FftwFree {
  void operator()(void* p) const { fftwf_free(p); }
};
template <class T>
using FftwBuffer = std::unique_ptr<T, FftwFree>;

}  // namespace

struct RealFft2d::Impl {
  Plans plans;
  int half_cols = 0;
  FftwBuffer<float> input, surface;
  FftwBuffer<fftwf_complex> spectrum[2], cross;
  cv::Mat surface_view;
};

const char* RealFft2d::backend() { return "fftw3f"; }

void RealFft2d::prepare(cv::Size size) {
  check_size(size);
  impl_ = std::make_unique<Impl>();
  impl_->plans = plans_for(size);
  impl_->half_cols = size.width / 2 + 1;
  const std::size_t real = static_cast<std::size_t>(size.height) * size.width;
  const std::size_t half = static_cast<std::size_t>(size.height) * impl_->half_cols;
  impl_->input.reset(fftwf_alloc_real(real));
  impl_->surface.reset(fftwf_alloc_real(real));
  for (auto& s : impl_->spectrum) s.reset(fftwf_alloc_complex(half));
  impl_->cross.reset(fftwf_alloc_complex(half));
  if (!impl_->input || !impl_->surface || !impl_->spectrum[0] || !impl_->spectrum[1] ||
      !impl_->cross) {
    throw std::bad_alloc();
  }
  size_ = size;
  input_ = cv::Mat(size, CV_32F, impl_->input.get());
  input_.setTo(0.0f);
  impl_->surface_view = cv::Mat(size, CV_32F, impl_->surface.get());
}

void RealFft2d::forward(int slot, int /*nonzero_rows*/) {
  fftwf_execute_dft_r2c(impl_->plans.forward, impl_->input.get(), impl_->spectrum[slot].get());
}

const cv::Mat& RealFft2d::correlate(int a, int b) {
  cross_power_half(reinterpret_cast<const float*>(impl_->spectrum[a].get()),
                   reinterpret_cast<const float*>(impl_->spectrum[b].get()),
                   reinterpret_cast<float*>(impl_->cross.get()), size_.height, impl_->half_cols);
  fftwf_execute_dft_c2r(impl_->plans.inverse, impl_->cross.get(), impl_->surface.get());
  return impl_->surface_view;
}

#elif FURROW_HAVE_KISSFFT

// KissFFT (BSD-3, Debian libkissfft-dev) as row-column transforms: real FFTs along the rows
// (kiss_fftr), complex FFTs down the half-spectrum columns (kiss_fft). Not kiss_fftndr: Debian 12's
// 131.1.0-4.1~deb12u1 (the CVE-2026-41445 fix) refuses every size above 52x52 there
// (mborgerding/kissfft#129). Configurations are read-only while transforming; the column scratch
// is per instance, so instances run on any thread. The spectra have FFTW's r2c layout.
struct RealFft2d::Impl {
  struct CfgFree {
    void operator()(void* p) const { kiss_fft_free(p); }
  };
  std::unique_ptr<kiss_fftr_state, CfgFree> row_forward, row_inverse;
  std::unique_ptr<kiss_fft_state, CfgFree> col_forward, col_inverse;
  int half_cols = 0;
  std::vector<kiss_fft_cpx> spectrum[2], cross, column;
  cv::Mat surface;

  // In-place complex FFT of every column of a rows x half_cols spectrum.
  void columns(kiss_fft_cfg cfg, kiss_fft_cpx* spec, int rows) {
    for (int c = 0; c < half_cols; ++c) {
      kiss_fft_stride(cfg, spec + c, column.data(), half_cols);
      for (int r = 0; r < rows; ++r) spec[static_cast<std::size_t>(r) * half_cols + c] = column[r];
    }
  }
};

const char* RealFft2d::backend() { return "kissfft"; }

void RealFft2d::prepare(cv::Size size) {
  check_size(size);
  impl_ = std::make_unique<Impl>();
  impl_->row_forward.reset(kiss_fftr_alloc(size.width, 0, nullptr, nullptr));
  impl_->row_inverse.reset(kiss_fftr_alloc(size.width, 1, nullptr, nullptr));
  impl_->col_forward.reset(kiss_fft_alloc(size.height, 0, nullptr, nullptr));
  impl_->col_inverse.reset(kiss_fft_alloc(size.height, 1, nullptr, nullptr));
  if (!impl_->row_forward || !impl_->row_inverse || !impl_->col_forward || !impl_->col_inverse) {
    throw std::runtime_error("KissFFT could not set up a " + std::to_string(size.width) + "x" +
                             std::to_string(size.height) + " transform");
  }
  impl_->half_cols = size.width / 2 + 1;
  const std::size_t half = static_cast<std::size_t>(size.height) * impl_->half_cols;
  for (auto& s : impl_->spectrum) s.resize(half);
  impl_->cross.resize(half);
  impl_->column.resize(size.height);
  size_ = size;
  input_ = cv::Mat::zeros(size, CV_32F);
  impl_->surface.create(size, CV_32F);
}

void RealFft2d::forward(int slot, int nonzero_rows) {
  const int rows = size_.height, hc = impl_->half_cols;
  const int live = nonzero_rows > 0 && nonzero_rows < rows ? nonzero_rows : rows;
  kiss_fft_cpx* spec = impl_->spectrum[slot].data();
  for (int r = 0; r < live; ++r) {
    kiss_fftr(impl_->row_forward.get(), input_.ptr<float>(r), spec + static_cast<std::size_t>(r) * hc);
  }
  std::fill(spec + static_cast<std::size_t>(live) * hc, spec + static_cast<std::size_t>(rows) * hc,
            kiss_fft_cpx{0.0f, 0.0f});
  impl_->columns(impl_->col_forward.get(), spec, rows);
}

const cv::Mat& RealFft2d::correlate(int a, int b) {
  const int rows = size_.height, hc = impl_->half_cols;
  kiss_fft_cpx* cross = impl_->cross.data();
  cross_power_half(reinterpret_cast<const float*>(impl_->spectrum[a].data()),
                   reinterpret_cast<const float*>(impl_->spectrum[b].data()),
                   reinterpret_cast<float*>(cross), rows, hc);
  impl_->columns(impl_->col_inverse.get(), cross, rows);
  for (int r = 0; r < rows; ++r) {
    kiss_fftri(impl_->row_inverse.get(), cross + static_cast<std::size_t>(r) * hc,
               impl_->surface.ptr<float>(r));
  }
  return impl_->surface;
}

#else  // cv::dft

struct RealFft2d::Impl {
  cv::Mat spectrum[2], cross, surface;
};

const char* RealFft2d::backend() { return "opencv"; }

void RealFft2d::prepare(cv::Size size) {
  check_size(size);
  impl_ = std::make_unique<Impl>();
  size_ = size;
  input_ = cv::Mat::zeros(size, CV_32F);
}

void RealFft2d::forward(int slot, int nonzero_rows) {
  cv::dft(input_, impl_->spectrum[slot], 0, nonzero_rows);
}

// OpenCV's packed CCS layout: per row, column 0 (and cols-1, cols even) are real; the others pair
// as (re, im). The real columns are packed along the rows the same way: row 0 (and rows-1) real.
// The purely real bins carry no shift phase; cv::phaseCorrelate effectively zeroes them too (its
// magSpectrums squares real bins, so they become 1/P).
const cv::Mat& RealFft2d::correlate(int ia, int ib) {
  const cv::Mat& a = impl_->spectrum[ia];
  const cv::Mat& b = impl_->spectrum[ib];
  cv::Mat& c = impl_->cross;
  const int rows = a.rows;
  const int cols = a.cols;
  c.create(rows, cols, CV_32F);
  for (int i = 0; i < rows; ++i) {
    const float* pa = a.ptr<float>(i);
    const float* pb = b.ptr<float>(i);
    float* pc = c.ptr<float>(i);
    for (int j = 1; j < cols - 1; j += 2) {
      normalise_complex(pa[j], pa[j + 1], pb[j], pb[j + 1], pc[j], pc[j + 1]);
    }
  }
  for (const int j : {0, cols - 1}) {
    c.at<float>(0, j) = 0.0f;
    for (int i = 1; i < rows - 1; i += 2) {
      normalise_complex(a.at<float>(i, j), a.at<float>(i + 1, j), b.at<float>(i, j),
                        b.at<float>(i + 1, j), c.at<float>(i, j), c.at<float>(i + 1, j));
    }
    c.at<float>(rows - 1, j) = 0.0f;
  }
  cv::dft(c, impl_->surface, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT);
  return impl_->surface;
}

#endif

RealFft2d::RealFft2d() = default;
RealFft2d::~RealFft2d() = default;
RealFft2d::RealFft2d(RealFft2d&&) noexcept = default;
RealFft2d& RealFft2d::operator=(RealFft2d&&) noexcept = default;

}  // namespace furrow::vo
