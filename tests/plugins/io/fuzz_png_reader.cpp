// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: PngReader::decode_fast (plugins/io/png_reader.cpp, instrumented in the fuzz
// build) on three kinds of input made from the fuzzer's bytes:
//   - a file that starts with the PNG signature, as it is;
//   - the same file with every chunk CRC recomputed, so that mutations reach past the CRC check
//     into the header and size checks;
//   - any other input: 13 bytes of IHDR fields and then the raw (filtered) scanlines, which the
//     harness compresses into a valid PNG, so that mutations reach the row filters.
// Besides crashes, sanitizer reports and allocations past libFuzzer's -malloc_limit_mb (a header
// claiming a huge image): whatever the fast path accepts is an 8-bit grey or BGR image within the
// size limit and, as png_reader.hpp promises, exactly what cv::imdecode makes of the same bytes
// when OpenCV decodes them too. Seeds in fuzz_corpus/png_reader/; see docs/testing.md.
#include <libdeflate.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <vector>

#include "io/png_reader.hpp"

namespace {

constexpr std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};

void check(bool ok) {
  if (!ok) std::abort();
}

void put_be32(std::vector<std::uint8_t>& v, std::size_t at, std::uint32_t x) {
  v[at] = static_cast<std::uint8_t>(x >> 24);
  v[at + 1] = static_cast<std::uint8_t>(x >> 16);
  v[at + 2] = static_cast<std::uint8_t>(x >> 8);
  v[at + 3] = static_cast<std::uint8_t>(x);
}

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

void add_chunk(std::vector<std::uint8_t>& png, const char* type, const std::uint8_t* data,
               std::size_t n) {
  const std::size_t at = png.size();
  png.resize(at + 12 + n);
  put_be32(png, at, static_cast<std::uint32_t>(n));
  std::memcpy(png.data() + at + 4, type, 4);
  if (n) std::memcpy(png.data() + at + 8, data, n);
  put_be32(png, at + 8 + n, libdeflate_crc32(0, png.data() + at + 4, 4 + n));
}

std::vector<std::uint8_t> fix_crcs(const std::uint8_t* f, std::size_t size) {
  std::vector<std::uint8_t> v(f, f + size);
  std::size_t i = 8;
  while (i + 12 <= size) {
    const std::uint32_t n = be32(f + i);
    if (n > size - i - 12) break;
    put_be32(v, i + 8 + n, libdeflate_crc32(0, v.data() + i + 4, 4 + static_cast<std::size_t>(n)));
    i += 12 + static_cast<std::size_t>(n);
  }
  return v;
}

std::vector<std::uint8_t> build_png(const std::uint8_t* ihdr, const std::uint8_t* raw,
                                    std::size_t raw_size) {
  static libdeflate_compressor* compressor = libdeflate_alloc_compressor(1);
  std::vector<std::uint8_t> z(libdeflate_zlib_compress_bound(compressor, raw_size));
  z.resize(libdeflate_zlib_compress(compressor, raw, raw_size, z.data(), z.size()));
  std::vector<std::uint8_t> png(kSignature, kSignature + 8);
  add_chunk(png, "IHDR", ihdr, 13);
  add_chunk(png, "IDAT", z.data(), z.size());
  add_chunk(png, "IEND", nullptr, 0);
  return png;
}

void decode(const std::uint8_t* data, std::size_t size) {
  static furrow::io::PngReader reader;  // reused, as the dataset reader does (buffers kept)
  cv::Mat fast;
  if (!reader.decode_fast(data, size, fast)) {
    check(fast.empty());  // "out untouched"
    return;
  }
  check(fast.type() == CV_8UC1 || fast.type() == CV_8UC3);
  check(fast.cols >= 1 && fast.rows >= 1 && fast.cols <= (1 << 16) && fast.rows <= (1 << 16));
  const cv::Mat bytes(1, static_cast<int>(size), CV_8UC1, const_cast<std::uint8_t*>(data));
  cv::Mat general;
  try {
    general = cv::imdecode(bytes, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
  }
  // libpng may refuse what the fast path takes (it is stricter about some ancillary chunks); what
  // both decode must agree to the bit.
  if (!general.empty()) {
    check(general.type() == fast.type() && general.size() == fast.size());
    check(cv::norm(general, fast, cv::NORM_INF) == 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size >= 8 && std::memcmp(data, kSignature, 8) == 0) {
    decode(data, size);
    const std::vector<std::uint8_t> fixed = fix_crcs(data, size);
    decode(fixed.data(), fixed.size());
  } else if (size >= 13) {
    const std::vector<std::uint8_t> png = build_png(data, data + 13, size - 13);
    decode(png.data(), png.size());
  }
  return 0;
}
