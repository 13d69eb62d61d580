// SPDX-License-Identifier: Apache-2.0
// PngReader (plugins/io/png_reader.hpp): the fast path must give exactly what cv::imread gives, and
// everything it does not handle must still decode through OpenCV.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "io/png_reader.hpp"
#include "io/png_writer.hpp"
#include "test_data.hpp"

namespace fs = std::filesystem;

namespace furrow::io {
namespace {

bool same(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.type() == b.type() && a.size() == b.size() && cv::norm(a, b, cv::NORM_INF) == 0;
}

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() / ("furrow_png_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::vector<std::uint8_t> bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

void write_bytes(const fs::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream(p, std::ios::binary).write(reinterpret_cast<const char*>(b.data()),
                                           static_cast<std::streamsize>(b.size()));
}

// Smooth + noisy content so the encoder picks every filter type across rows.
cv::Mat content(int rows, int cols, int type, int seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(m, cv::RNG::UNIFORM, 0, 256);
  for (int y = 0; y < rows / 2; ++y) {
    for (int x = 0; x < cols * m.channels(); ++x) m.ptr<std::uint8_t>(y)[x] = static_cast<std::uint8_t>((x + 3 * y) & 0xff);
  }
  return m;
}

TEST(PngReader, FastPathMatchesImreadOnWhatFurrowWrites) {
  const fs::path dir = temp_dir();
  PngReader reader;
  int n = 0;
  for (int type : {CV_8UC1, CV_8UC3}) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(3, 7), cv::Size(641, 37), cv::Size(320, 240)}) {
      for (int level : {0, 1, 9}) {
        const cv::Mat img = content(size.height, size.width, type, ++n);
        const fs::path p = dir / ("img" + std::to_string(n) + ".png");
        ASSERT_TRUE(cv::imwrite(p.string(), img, {cv::IMWRITE_PNG_COMPRESSION, level}));
        const cv::Mat ours = reader.read(p);
        EXPECT_TRUE(same(ours, cv::imread(p.string(), cv::IMREAD_UNCHANGED))) << p;
        EXPECT_TRUE(same(ours, img)) << p;
      }
    }
  }
  EXPECT_EQ(reader.fast_decodes(), n);
  EXPECT_EQ(reader.fallbacks(), 0);
  fs::remove_all(dir);
}

TEST(PngReader, OtherPngsGoThroughOpenCv) {
  const fs::path dir = temp_dir();
  PngReader reader;
  // 16-bit, with alpha: not the fast path, still decoded, still imread's result.
  cv::Mat deep(20, 30, CV_16UC1);
  cv::randu(deep, 0, 65535);
  cv::Mat bgra(20, 30, CV_8UC4);
  cv::randu(bgra, 0, 255);
  for (const auto& [name, img] : {std::pair{"deep.png", deep}, std::pair{"bgra.png", bgra}}) {
    const fs::path p = dir / name;
    ASSERT_TRUE(cv::imwrite(p.string(), img));
    EXPECT_TRUE(same(reader.read(p), img)) << name;
  }
  EXPECT_EQ(reader.fast_decodes(), 0);
  EXPECT_EQ(reader.fallbacks(), 2);

  // A flipped bit (CRC mismatch) and a truncated file: never a crash, and never pixels that
  // OpenCV would not give either.
  const cv::Mat grey = content(40, 50, CV_8UC1, 99);
  ASSERT_TRUE(cv::imwrite((dir / "grey.png").string(), grey));
  std::vector<std::uint8_t> b = bytes(dir / "grey.png");
  std::vector<std::uint8_t> flipped = b;
  flipped[b.size() / 2] ^= 0x10;
  write_bytes(dir / "flipped.png", flipped);
  std::uint8_t* data = flipped.data();
  cv::Mat fast;
  EXPECT_FALSE(reader.decode_fast(data, flipped.size(), fast));
  EXPECT_TRUE(same(reader.read(dir / "flipped.png"),
                   cv::imread((dir / "flipped.png").string(), cv::IMREAD_UNCHANGED)));
  for (std::size_t keep : {std::size_t{0}, std::size_t{8}, std::size_t{40}, b.size() / 2, b.size() - 1}) {
    write_bytes(dir / "cut.png", std::vector<std::uint8_t>(b.begin(), b.begin() + static_cast<long>(keep)));
    cv::Mat expect;
    try {
      expect = cv::imread((dir / "cut.png").string(), cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception&) {
    }
    EXPECT_TRUE(same(reader.read(dir / "cut.png"), expect)) << keep << " bytes";
  }
  EXPECT_TRUE(reader.read(dir / "absent.png").empty());
  fs::remove_all(dir);
}

// A small, well-formed file (valid CRCs and zlib stream) whose header claims 32262 x 54021 grey
// pixels: the fast path must refuse it from the sizes alone, before it allocates the 1.7 GB the
// header asks for (found by fuzz_png_reader, which ran out of memory on it). Peak RSS is the
// witness: the allocation is zero-filled, so it would be resident.
TEST(PngReader, HeaderClaimingAHugeImageIsRefusedBeforeAllocating) {
  const auto crc32 = [](const std::vector<std::uint8_t>& v, std::size_t from) {
    std::uint32_t c = 0xffffffffu;
    for (std::size_t i = from; i < v.size(); ++i) {
      c ^= v[i];
      for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
    }
    return ~c;
  };
  const auto be32 = [](std::vector<std::uint8_t>& v, std::uint32_t x) {
    for (int s = 24; s >= 0; s -= 8) v.push_back(static_cast<std::uint8_t>(x >> s));
  };
  std::vector<std::uint8_t> png = {137, 80, 78, 71, 13, 10, 26, 10};
  const auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    be32(png, static_cast<std::uint32_t>(data.size()));
    const std::size_t from = png.size();
    png.insert(png.end(), type, type + 4);
    png.insert(png.end(), data.begin(), data.end());
    std::vector<std::uint8_t> typed(png.begin() + static_cast<long>(from), png.end());
    be32(png, crc32(typed, 0));
  };
  std::vector<std::uint8_t> ihdr;
  be32(ihdr, 32262);
  be32(ihdr, 54021);
  ihdr.insert(ihdr.end(), {8, 0, 0, 0, 0});
  // zlib, one stored block of 8 zero bytes, Adler-32 of them (= 0x00080001).
  const std::vector<std::uint8_t> idat = {0x78, 0x01, 0x01, 8, 0, 0xf7, 0xff, 0, 0, 0, 0,
                                          0,    0,    0,    0, 0, 0x00, 0x08, 0, 1};
  chunk("IHDR", ihdr);
  chunk("IDAT", idat);
  chunk("IEND", {});
  rusage before{}, after{};
  getrusage(RUSAGE_SELF, &before);
  PngReader reader;
  cv::Mat out;
  EXPECT_FALSE(reader.decode_fast(png.data(), png.size(), out));
  EXPECT_TRUE(out.empty());
  getrusage(RUSAGE_SELF, &after);
  EXPECT_LT(after.ru_maxrss - before.ru_maxrss, 256 * 1024) << "peak RSS grew (KiB)";
}

// The dataset writer's PNGs: any reader gets the pixels back (OpenCV's libpng and our fast path),
// and they cost about what OpenCV's own PNGs cost on disk.
TEST(PngWriter, RoundTripsThroughOpenCvAndPngReader) {
  const fs::path dir = temp_dir();
  PngWriter writer(1);
  PngReader reader;
  int n = 0;
  for (int type : {CV_8UC1, CV_8UC3}) {
    for (const cv::Size size : {cv::Size(1, 1), cv::Size(5, 3), cv::Size(641, 37), cv::Size(320, 240)}) {
      const cv::Mat img = content(size.height, size.width, type, 50 + ++n);
      const fs::path p = dir / ("w" + std::to_string(n) + ".png");
      std::string err;
      ASSERT_TRUE(writer.write(p, img, &err)) << err;
      EXPECT_TRUE(same(cv::imread(p.string(), cv::IMREAD_UNCHANGED), img)) << p;
      EXPECT_TRUE(same(reader.read(p), img)) << p;
      if (size.area() >= 320 * 240) {
        std::vector<std::uint8_t> ours, theirs;
        ASSERT_TRUE(writer.encode(img, ours));
        ASSERT_TRUE(cv::imencode(".png", img, theirs, {cv::IMWRITE_PNG_COMPRESSION, 1}));
        EXPECT_LT(ours.size(), theirs.size() * 1.15) << "Up-filtered PNG much larger than libpng's";
      }
    }
  }
  EXPECT_EQ(reader.fallbacks(), 0);
  // A non-contiguous view (ROI) is written as its own pixels.
  const cv::Mat big = content(60, 80, CV_8UC3, 7);
  const cv::Mat roi = big(cv::Rect(3, 5, 41, 29));
  std::string err;
  ASSERT_TRUE(writer.write(dir / "roi.png", roi, &err)) << err;
  EXPECT_TRUE(same(cv::imread((dir / "roi.png").string(), cv::IMREAD_UNCHANGED), roi));
  // What a dataset does not store is refused, and an unwritable path names the file.
  std::vector<std::uint8_t> bytes_out;
  EXPECT_FALSE(writer.encode(cv::Mat(4, 4, CV_16UC1, cv::Scalar(9)), bytes_out));
  EXPECT_FALSE(writer.encode(cv::Mat(4, 4, CV_8UC4, cv::Scalar(9)), bytes_out));
  EXPECT_FALSE(writer.encode(cv::Mat(), bytes_out));
  EXPECT_FALSE(writer.write(dir / "no" / "such" / "dir.png", big, &err));
  EXPECT_NE(err.find("dir.png"), std::string::npos) << err;
  fs::remove_all(dir);
}

// Real PNGs written by other encoders (Middlebury, texture photos): whatever path they take, the
// result is imread's.
TEST(PngReader, RealPngsMatchImread) {
  FURROW_REQUIRE_SHARED_DATA("flow/middlebury");
  PngReader reader;
  int files = 0;
  for (const auto& e : fs::recursive_directory_iterator(::furrow::test::shared_data_dir())) {
    if (e.path().extension() != ".png" || files >= 40) continue;
    ++files;
    EXPECT_TRUE(same(reader.read(e.path()), cv::imread(e.path().string(), cv::IMREAD_UNCHANGED)))
        << e.path();
  }
  EXPECT_GT(files, 5);
  std::cout << files << " real PNGs: " << reader.fast_decodes() << " fast, " << reader.fallbacks()
            << " through OpenCV\n";
}

}  // namespace
}  // namespace furrow::io
