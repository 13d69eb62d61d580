// SPDX-License-Identifier: Apache-2.0
#pragma once
// 2-D DFT of a real image and back, for the phase correlator (thesis 4.1). Three back ends,
// chosen at build time (CMake FURROW_FFT):
//  - FFTW 3 (single precision, Debian libfftw3-dev) when the build found it (FURROW_HAVE_FFTW):
//    about 2.5x faster than cv::dft at 320x240 (docs/vo.md). Plans are made once per size with
//    FFTW_ESTIMATE (deterministic, no timing runs) under a process-wide lock and shared; each
//    instance executes them on its own aligned buffers, which FFTW allows from any thread.
//  - KissFFT (BSD-3, Debian libkissfft-dev, FURROW_HAVE_KISSFFT): permissive, but slower than
//    cv::dft here (docs/vo.md); kept so the comparison can be rerun.
//  - cv::dft otherwise, the default (CCS-packed spectrum), the same numbers to float rounding.
// All give the unnormalised transforms (inverse(forward(x)) = rows * cols * x).
#include <memory>
#include <opencv2/core.hpp>

namespace furrow::vo {

class RealFft2d {
 public:
  RealFft2d();
  ~RealFft2d();
  RealFft2d(RealFft2d&&) noexcept;
  RealFft2d& operator=(RealFft2d&&) noexcept;
  RealFft2d(const RealFft2d&) = delete;
  RealFft2d& operator=(const RealFft2d&) = delete;

  static const char* backend();  // "fftw3f", "kissfft" or "opencv"

  // Sizes the buffers and (FFTW) finds the plans. rows, cols > 0, both even.
  void prepare(cv::Size size);
  cv::Size size() const { return size_; }

  // The real input of forward(): CV_32F, size(); write the (windowed, padded) image here.
  cv::Mat& input() { return input_; }

  // Two spectrum slots (0, 1), so a caller keeps the previous frame's while making the next.
  // forward: transforms input() into slot `slot`; nonzero_rows: rows from it on are zero (a hint).
  void forward(int slot, int nonzero_rows);
  // Normalised cross power a * conj(b) / |a * conj(b)| (eq. 4.3) of slots a and b, with the
  // purely real bins (DC and Nyquist) and bins of no magnitude set to zero, inverse-transformed
  // into a real surface (CV_32F, size()), valid until the next call.
  const cv::Mat& correlate(int a, int b);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  cv::Size size_;
  cv::Mat input_;
};

}  // namespace furrow::vo
