// SPDX-License-Identifier: Apache-2.0
#include "io/png_writer.hpp"

#include <libdeflate.h>

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace furrow::io {

namespace {

void put32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  out.push_back(static_cast<std::uint8_t>(v >> 24));
  out.push_back(static_cast<std::uint8_t>(v >> 16));
  out.push_back(static_cast<std::uint8_t>(v >> 8));
  out.push_back(static_cast<std::uint8_t>(v));
}

// One chunk: length, type, data, CRC-32 over type and data (ISO/IEC 15948, 5.3).
void chunk(std::vector<std::uint8_t>& out, const char* type, const std::uint8_t* data,
           std::size_t n) {
  put32(out, static_cast<std::uint32_t>(n));
  const std::size_t type_at = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put32(out, static_cast<std::uint32_t>(libdeflate_crc32(0, out.data() + type_at, 4 + n)));
}

}  // namespace

struct PngWriter::Deflater {
  libdeflate_compressor* c = nullptr;
  ~Deflater() {
    if (c) libdeflate_free_compressor(c);
  }
};

PngWriter::PngWriter(int level) : deflater_(std::make_unique<Deflater>()) {
  deflater_->c = libdeflate_alloc_compressor(level < 1 ? 1 : level > 12 ? 12 : level);
}
PngWriter::~PngWriter() = default;
PngWriter::PngWriter(PngWriter&&) noexcept = default;
PngWriter& PngWriter::operator=(PngWriter&&) noexcept = default;

bool PngWriter::encode(const cv::Mat& image, std::vector<std::uint8_t>& png) {
  if (!deflater_ || !deflater_->c || image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3) || image.cols > (1 << 24) ||
      image.rows > (1 << 24)) {
    return false;
  }
  const int channels = image.channels();
  const std::size_t stride = static_cast<std::size_t>(image.cols) * channels;
  const std::size_t rows = static_cast<std::size_t>(image.rows);
  // Filter type 2 (Up) on every row: the byte minus the one above (the first row: above = 0).
  filtered_.resize((stride + 1) * rows);
  for (std::size_t y = 0; y < rows; ++y) {
    const std::uint8_t* row = image.ptr<std::uint8_t>(static_cast<int>(y));
    const std::uint8_t* up = y ? image.ptr<std::uint8_t>(static_cast<int>(y - 1)) : nullptr;
    std::uint8_t* out = filtered_.data() + y * (stride + 1);
    out[0] = 2;
    ++out;
    if (channels == 3) {  // BGR -> RGB, then Up
      for (std::size_t x = 0; x < stride; x += 3) {
        for (int k = 0; k < 3; ++k) {
          const std::uint8_t v = row[x + 2 - k];
          out[x + k] = static_cast<std::uint8_t>(v - (up ? up[x + 2 - k] : 0));
        }
      }
    } else if (up) {
      for (std::size_t x = 0; x < stride; ++x) out[x] = static_cast<std::uint8_t>(row[x] - up[x]);
    } else {
      std::memcpy(out, row, stride);
    }
  }
  idat_.resize(libdeflate_zlib_compress_bound(deflater_->c, filtered_.size()));
  const std::size_t n = libdeflate_zlib_compress(deflater_->c, filtered_.data(), filtered_.size(),
                                                 idat_.data(), idat_.size());
  if (n == 0) return false;
  png.clear();
  png.reserve(n + 64);
  static const std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  png.insert(png.end(), kSignature, kSignature + 8);
  std::uint8_t ihdr[13];
  const auto be = [](std::uint8_t* p, std::uint32_t v) {
    p[0] = static_cast<std::uint8_t>(v >> 24);
    p[1] = static_cast<std::uint8_t>(v >> 16);
    p[2] = static_cast<std::uint8_t>(v >> 8);
    p[3] = static_cast<std::uint8_t>(v);
  };
  be(ihdr, static_cast<std::uint32_t>(image.cols));
  be(ihdr + 4, static_cast<std::uint32_t>(image.rows));
  ihdr[8] = 8;                        // bit depth
  ihdr[9] = channels == 1 ? 0 : 2;    // grey / truecolour
  ihdr[10] = ihdr[11] = ihdr[12] = 0;  // deflate, adaptive filtering method 0, no interlace
  chunk(png, "IHDR", ihdr, sizeof ihdr);
  chunk(png, "IDAT", idat_.data(), n);
  chunk(png, "IEND", nullptr, 0);
  return true;
}

bool PngWriter::write(const std::filesystem::path& path, const cv::Mat& image,
                      std::string* error) {
  if (!encode(image, png_)) {
    if (error) *error = "cannot encode '" + path.string() + "' (8-bit grey or BGR only)";
    return false;
  }
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) {
    if (error) *error = "cannot write '" + path.string() + "': " + std::strerror(errno);
    return false;
  }
  const bool ok = std::fwrite(png_.data(), 1, png_.size(), f) == png_.size();
  const int err = errno;
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) {
    if (error) *error = "cannot write '" + path.string() + "': " + std::strerror(ok ? errno : err);
    return false;
  }
  return true;
}

}  // namespace furrow::io
