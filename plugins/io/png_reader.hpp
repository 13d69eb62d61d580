// SPDX-License-Identifier: Apache-2.0
#pragma once
// Fast decoding of the PNGs Furrow writes (8-bit grey or RGB, not interlaced): chunks parsed and
// CRC-checked here, the zlib stream inflated by libdeflate (about twice zlib's speed), the row
// filters undone here. Anything else (palette, 16-bit, alpha, interlaced, a bad CRC, a truncated
// file) goes to cv::imdecode after the header's bounds were checked, so the result is always what cv::imread(path, IMREAD_UNCHANGED)
// gives: the same pixels, BGR channel order, CV_8UC1 / CV_8UC3.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace furrow::io {

class PngReader {
 public:
  PngReader();
  ~PngReader();
  PngReader(PngReader&&) noexcept;
  PngReader& operator=(PngReader&&) noexcept;

  // Sane bounds, checked against the header before anything is allocated: at most 16384 pixels
  // a side and 64 Mpixel (a 640 x 480 frame is 0.3), at most 512 MiB of file, and no more
  // pixels than the compressed data could hold.
  static constexpr std::uint32_t kMaxSide = 16384;
  static constexpr std::uint64_t kMaxPixels = std::uint64_t{1} << 26;
  static constexpr std::uint64_t kMaxFileBytes = std::uint64_t{512} << 20;

  // The image in `path`; empty when the file cannot be read or decoded (error() says why). Only
  // PNG content is accepted, whatever the name: a JPEG renamed .png is refused, not decoded
  // into a lossy frame. Not thread-safe: one reader per thread (it keeps its buffers and the
  // inflater across calls).
  cv::Mat read(const std::filesystem::path& path);
  // Why the last read() returned an empty image ("" after a success).
  const std::string& error() const { return error_; }
  // Decodes PNG bytes; false (out untouched) when the fast path does not apply or the data is bad.
  bool decode_fast(const std::uint8_t* data, std::size_t size, cv::Mat& out);

  std::int64_t fast_decodes() const { return fast_; }
  std::int64_t fallbacks() const { return fallback_; }

 private:
  struct Inflater;
  std::unique_ptr<Inflater> inflater_;
  std::vector<std::uint8_t> file_, idat_, raw_;
  std::int64_t fast_ = 0, fallback_ = 0;
  std::string error_;
  bool check_header(const std::uint8_t* data, std::size_t size);
};

}  // namespace furrow::io
