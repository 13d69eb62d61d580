// SPDX-License-Identifier: Apache-2.0
#include "io/png_reader.hpp"

#include <libdeflate.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <string>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace furrow::io {

namespace {

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) |
         std::uint32_t{p[3]};
}

inline std::uint8_t paeth(int a, int b, int c) {
  const int p = a + b - c;
  const int pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return static_cast<std::uint8_t>(a);
  return static_cast<std::uint8_t>(pb <= pc ? b : c);
}

// PNG row filters (ISO/IEC 15948, 9.2), undone into dst; prev is the row above (already
// unfiltered) or null for the first row, which the standard treats as zeros. BPP is a template
// argument so the per-byte loops carry no branches: Average and Paeth depend on the byte BPP to
// the left, so the channels of a pixel are independent chains the CPU runs side by side.
template <int BPP>
bool unfilter_row(int type, const std::uint8_t* src, const std::uint8_t* prev, std::uint8_t* dst,
                  std::size_t n) {
  static const std::uint8_t kZeros[3 * PngReader::kMaxSide] = {};
  if (!prev) prev = kZeros;  // n <= 3 * kMaxSide (width limit below)
  switch (type) {
    case 0:
      std::memcpy(dst, src, n);
      return true;
    case 1:
      for (std::size_t x = 0; x < BPP; ++x) dst[x] = src[x];
      for (std::size_t x = BPP; x < n; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + dst[x - BPP]);
      return true;
    case 2:
      for (std::size_t x = 0; x < n; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + prev[x]);
      return true;
    case 3:
      for (std::size_t x = 0; x < BPP; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + (prev[x] >> 1));
      for (std::size_t x = BPP; x < n; ++x) {
        dst[x] = static_cast<std::uint8_t>(src[x] + ((dst[x - BPP] + prev[x]) >> 1));
      }
      return true;
    case 4:
      for (std::size_t x = 0; x < BPP; ++x) dst[x] = static_cast<std::uint8_t>(src[x] + prev[x]);
      for (std::size_t x = BPP; x < n; ++x) {
        dst[x] = static_cast<std::uint8_t>(src[x] + paeth(dst[x - BPP], prev[x], prev[x - BPP]));
      }
      return true;
    default:
      return false;
  }
}

}  // namespace

struct PngReader::Inflater {
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  ~Inflater() {
    if (d) libdeflate_free_decompressor(d);
  }
};

PngReader::PngReader() : inflater_(std::make_unique<Inflater>()) {}
PngReader::~PngReader() = default;
PngReader::PngReader(PngReader&&) noexcept = default;
PngReader& PngReader::operator=(PngReader&&) noexcept = default;

bool PngReader::decode_fast(const std::uint8_t* f, std::size_t size, cv::Mat& out) {
  static const std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (!inflater_ || !inflater_->d || size < 8 + 25 || std::memcmp(f, kSignature, 8) != 0) {
    return false;
  }
  std::uint32_t width = 0, height = 0;
  int colour = -1, depth = 0;
  bool header = false, end = false;
  idat_.clear();
  // One IDAT chunk (what Furrow's writer and most encoders write): inflate it in place instead
  // of copying the whole compressed image into idat_ first.
  const std::uint8_t* only_idat = nullptr;
  std::size_t only_idat_size = 0;
  int idat_chunks = 0;
  std::size_t i = 8;
  while (i + 12 <= size) {
    const std::uint32_t n = be32(f + i);
    if (n > size - i - 12) return false;  // truncated
    const std::uint8_t* type = f + i + 4;
    const std::uint8_t* data = f + i + 8;
    if (libdeflate_crc32(0, type, 4 + static_cast<std::size_t>(n)) != be32(data + n)) return false;
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (n != 13 || header) return false;
      width = be32(data);
      height = be32(data + 4);
      depth = data[8];
      colour = data[9];
      // compression 0, filter method 0, no interlace: anything else takes the general path.
      if (data[10] != 0 || data[11] != 0 || data[12] != 0) return false;
      header = true;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      if (++idat_chunks == 1) {
        only_idat = data;
        only_idat_size = n;
      } else {
        if (idat_chunks == 2) idat_.insert(idat_.end(), only_idat, only_idat + only_idat_size);
        idat_.insert(idat_.end(), data, data + n);
      }
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      end = true;
      break;
    } else if ((type[0] & 0x20) == 0) {
      return false;  // a critical chunk we do not handle (PLTE, ...)
    }
    i += 12 + static_cast<std::size_t>(n);
  }
  if (!header || !end || depth != 8 || (colour != 0 && colour != 2)) return false;
  const std::uint8_t* compressed = idat_chunks == 1 ? only_idat : idat_.data();
  const std::size_t compressed_size = idat_chunks == 1 ? only_idat_size : idat_.size();
  if (width == 0 || height == 0 || width > kMaxSide || height > kMaxSide ||
      static_cast<std::uint64_t>(width) * height > kMaxPixels) {
    return false;
  }
  // No more output than the compressed data can hold (zlib: about 1032:1 at best).
  if ((static_cast<std::uint64_t>(width) * (colour == 0 ? 1 : 3) + 1) * height >
      static_cast<std::uint64_t>(compressed_size) * 1032 + 4096) {
    return false;
  }
  const std::size_t bpp = colour == 0 ? 1 : 3;
  const std::size_t stride = static_cast<std::size_t>(width) * bpp;
  raw_.resize((stride + 1) * height);
  std::size_t got = 0;
  if (libdeflate_zlib_decompress(inflater_->d, compressed, compressed_size, raw_.data(),
                                 raw_.size(), &got) != LIBDEFLATE_SUCCESS ||
      got != raw_.size()) {
    return false;
  }
  cv::Mat img(static_cast<int>(height), static_cast<int>(width), colour == 0 ? CV_8UC1 : CV_8UC3);
  const std::uint8_t* prev = nullptr;
  for (std::uint32_t y = 0; y < height; ++y) {
    const std::uint8_t* src = raw_.data() + static_cast<std::size_t>(y) * (stride + 1);
    std::uint8_t* dst = img.ptr<std::uint8_t>(static_cast<int>(y));
    const bool ok = bpp == 1 ? unfilter_row<1>(src[0], src + 1, prev, dst, stride)
                             : unfilter_row<3>(src[0], src + 1, prev, dst, stride);
    if (!ok) return false;
    prev = dst;
  }
  if (colour == 2) cv::cvtColor(img, img, cv::COLOR_RGB2BGR);  // PNG stores RGB; OpenCV is BGR
  out = img;
  return true;
}

namespace {

// What a file that is not a PNG looks like, for the error message.
const char* sniff(const std::vector<std::uint8_t>& f) {
  auto starts = [&](std::initializer_list<int> magic) {
    if (f.size() < magic.size()) return false;
    std::size_t k = 0;
    for (int b : magic) {
      if (f[k++] != static_cast<std::uint8_t>(b)) return false;
    }
    return true;
  };
  if (starts({0xFF, 0xD8, 0xFF})) return "a JPEG (lossy, not a dataset frame)";
  if (starts({'B', 'M'})) return "a BMP";
  if (starts({'G', 'I', 'F'})) return "a GIF";
  if (starts({'I', 'I', 42, 0}) || starts({'M', 'M', 0, 42})) return "a TIFF";
  if (starts({'R', 'I', 'F', 'F'})) return "a RIFF/WebP";
  return "not a PNG";
}

}  // namespace

bool PngReader::check_header(const std::uint8_t* f, std::size_t size) {
  static const std::uint8_t kSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
  if (size < 8 || std::memcmp(f, kSignature, 8) != 0) {
    error_ = std::string("the file is ") + sniff(file_) + ", not a PNG (wrong content for a .png)";
    return false;
  }
  // The IHDR chunk comes first (PNG 5.6): 13 bytes at offset 16.
  if (size < 8 + 8 + 13 + 4 || std::memcmp(f + 12, "IHDR", 4) != 0 || be32(f + 8) != 13) {
    error_ = "truncated or malformed PNG header";
    return false;
  }
  const std::uint32_t w = be32(f + 16), h = be32(f + 20);
  const int depth = f[24], colour = f[25];
  int channels = 1;
  if (colour == 2) channels = 3;
  if (colour == 4) channels = 2;
  if (colour == 6) channels = 4;
  const std::uint64_t bytes_per_sample = depth == 16 ? 2 : 1;
  // Bounds before any allocation: a few hundred bytes claiming 65536 x 16384 pixels made the
  // decoders allocate a GiB before failing.
  if (w == 0 || h == 0 || w > kMaxSide || h > kMaxSide ||
      static_cast<std::uint64_t>(w) * h > kMaxPixels) {
    error_ = "PNG header claims " + std::to_string(w) + " x " + std::to_string(h) +
             " pixels, beyond the limit (" + std::to_string(kMaxSide) + " per side, " +
             std::to_string(kMaxPixels) + " in all)";
    return false;
  }
  // zlib's best ratio is about 1032:1: a file this small cannot hold that many pixels.
  const std::uint64_t raw = (static_cast<std::uint64_t>(w) * channels * bytes_per_sample + 1) * h;
  if (raw > static_cast<std::uint64_t>(size) * 1032 + 4096) {
    error_ = "PNG header claims " + std::to_string(w) + " x " + std::to_string(h) +
             " pixels, but the file has only " + std::to_string(size) +
             " bytes (truncated or corrupt)";
    return false;
  }
  return true;
}

cv::Mat PngReader::read(const std::filesystem::path& path) {
  error_.clear();
  std::FILE* fp = std::fopen(path.c_str(), "rb");
  if (!fp) {
    error_ = std::string("cannot open: ") + std::strerror(errno);
    return {};
  }
  file_.clear();
  if (std::fseek(fp, 0, SEEK_END) == 0) {
    const long size = std::ftell(fp);
    if (size > 0 && static_cast<std::uint64_t>(size) > kMaxFileBytes) {
      std::fclose(fp);
      error_ = "file of " + std::to_string(size) + " bytes is beyond the limit for a frame";
      return {};
    }
    if (size > 0 && std::fseek(fp, 0, SEEK_SET) == 0) {
      file_.resize(static_cast<std::size_t>(size));
      if (std::fread(file_.data(), 1, file_.size(), fp) != file_.size()) file_.clear();
    }
  }
  std::fclose(fp);
  if (file_.empty()) {
    error_ = "empty or unreadable file";
    return {};
  }
  if (!check_header(file_.data(), file_.size())) return {};
  cv::Mat out;
  if (decode_fast(file_.data(), file_.size(), out)) {
    ++fast_;
    return out;
  }
  ++fallback_;
  try {
    out = cv::imdecode(cv::Mat(1, static_cast<int>(file_.size()), CV_8UC1, file_.data()),
                       cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception&) {
    out.release();
  }
  if (out.empty()) error_ = "corrupt PNG (the image data does not decode)";
  return out;
}

}  // namespace furrow::io
