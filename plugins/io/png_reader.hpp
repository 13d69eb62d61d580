#pragma once
// Fast decoding of the PNGs Furrow writes (8-bit grey or RGB, not interlaced): chunks parsed and
// CRC-checked here, the zlib stream inflated by libdeflate (about twice zlib's speed), the row
// filters undone here. Anything else (palette, 16-bit, alpha, interlaced, a bad CRC, a truncated
// file) goes to cv::imdecode, so the result is always what cv::imread(path, IMREAD_UNCHANGED)
// gives: the same pixels, BGR channel order, CV_8UC1 / CV_8UC3.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

namespace furrow::io {

class PngReader {
 public:
  PngReader();
  ~PngReader();
  PngReader(PngReader&&) noexcept;
  PngReader& operator=(PngReader&&) noexcept;

  // The image in `path`; empty when the file cannot be read or decoded. Not thread-safe: one
  // reader per thread (it keeps its buffers and the inflater across calls).
  cv::Mat read(const std::filesystem::path& path);
  // Decodes PNG bytes; false (out untouched) when the fast path does not apply or the data is bad.
  bool decode_fast(const std::uint8_t* data, std::size_t size, cv::Mat& out);

  std::int64_t fast_decodes() const { return fast_; }
  std::int64_t fallbacks() const { return fallback_; }

 private:
  struct Inflater;
  std::unique_ptr<Inflater> inflater_;
  std::vector<std::uint8_t> file_, idat_, raw_;
  std::int64_t fast_ = 0, fallback_ = 0;
};

}  // namespace furrow::io
