// SPDX-License-Identifier: Apache-2.0
#include "io/import/image_source.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "io/import/text_table.hpp"

namespace furrow::importer {

namespace fs = std::filesystem;

bool natural_less(const std::string& a, const std::string& b) {
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    const bool da = std::isdigit(static_cast<unsigned char>(a[i]));
    const bool db = std::isdigit(static_cast<unsigned char>(b[j]));
    if (da && db) {
      std::size_t ie = i, je = j;
      while (ie < a.size() && std::isdigit(static_cast<unsigned char>(a[ie]))) ++ie;
      while (je < b.size() && std::isdigit(static_cast<unsigned char>(b[je]))) ++je;
      // Compare the numbers without leading zeros: longer is larger, then digit by digit.
      std::size_t za = i, zb = j;
      while (za + 1 < ie && a[za] == '0') ++za;
      while (zb + 1 < je && b[zb] == '0') ++zb;
      const std::size_t la = ie - za, lb = je - zb;
      if (la != lb) return la < lb;
      const int c = a.compare(za, la, b, zb, lb);
      if (c != 0) return c < 0;
      if ((ie - i) != (je - j)) return (ie - i) < (je - j);  // "7" before "07"
      i = ie;
      j = je;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  return a.size() - i < b.size() - j;
}

std::optional<std::string> number_in_name(const std::string& filename) {
  std::string stem = fs::path(filename).filename().string();
  // Drop the extension(s) that are not digits: "1305031102.175304.png" keeps its fraction.
  const std::size_t dot = stem.rfind('.');
  if (dot != std::string::npos) {
    const std::string ext = stem.substr(dot + 1);
    if (!ext.empty() && !std::all_of(ext.begin(), ext.end(), [](char c) {
          return std::isdigit(static_cast<unsigned char>(c));
        })) {
      stem.resize(dot);
    }
  }
  // The last run of digits, possibly "digits.digits".
  int end = static_cast<int>(stem.size()) - 1;
  while (end >= 0 && !std::isdigit(static_cast<unsigned char>(stem[end]))) --end;
  if (end < 0) return std::nullopt;
  int begin = end;
  while (begin > 0 && std::isdigit(static_cast<unsigned char>(stem[begin - 1]))) --begin;
  if (begin >= 2 && stem[begin - 1] == '.' && std::isdigit(static_cast<unsigned char>(stem[begin - 2]))) {
    int b2 = begin - 2;
    while (b2 > 0 && std::isdigit(static_cast<unsigned char>(stem[b2 - 1]))) --b2;
    begin = b2;
  }
  return stem.substr(begin, end - begin + 1);
}

namespace {

bool is_image_extension(const fs::path& p) {
  static const char* kExt[] = {".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm"};
  const std::string e = lower(p.extension().string());
  return std::any_of(std::begin(kExt), std::end(kExt), [&](const char* x) { return e == x; });
}

}  // namespace

std::vector<FrameRef> list_image_folder(const fs::path& dir, const std::string& pattern) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw ImportError(dir.string() + ": no such folder (the images to import)");
  }
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_regular_file(ec)) continue;
    const std::string name = e.path().filename().string();
    const bool ok = pattern.empty() ? is_image_extension(e.path())
                                    : fnmatch(pattern.c_str(), name.c_str(), 0) == 0;
    if (ok) names.push_back(name);
  }
  if (names.empty()) {
    throw ImportError(dir.string() + ": no image files" +
                      (pattern.empty() ? std::string(" (png, jpg, jpeg, bmp, tif, tiff, pgm, ppm)")
                                       : " matching '" + pattern + "'"));
  }
  std::sort(names.begin(), names.end(), natural_less);
  std::vector<FrameRef> out;
  out.reserve(names.size());
  for (const auto& n : names) out.push_back(FrameRef{dir / n, -1, std::nullopt, n});
  return out;
}

std::vector<FrameRef> read_image_list(const fs::path& list) {
  std::ifstream in(list);
  if (!in) throw ImportError(list.string() + ": cannot open (the image list)");
  std::vector<FrameRef> out;
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const std::string s = trim(line);
    if (s.empty() || s[0] == '#') continue;
    fs::path p(s);
    if (p.is_relative()) p = list.parent_path() / p;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) {
      throw ImportError(list.string() + ":" + std::to_string(line_no) + ": image '" + s +
                        "' not found (" + p.string() + ")");
    }
    out.push_back(FrameRef{p, -1, std::nullopt, p.filename().string()});
  }
  if (out.empty()) throw ImportError(list.string() + ": lists no image");
  return out;
}

struct VideoSource::Impl {
  cv::VideoCapture cap;
};

VideoSource::VideoSource(const fs::path& file) : impl_(std::make_unique<Impl>()), file_(file) {
  std::error_code ec;
  if (!fs::is_regular_file(file, ec)) throw ImportError(file.string() + ": no such video file");
  if (!impl_->cap.open(file.string(), cv::CAP_ANY) || !impl_->cap.isOpened()) {
    throw ImportError(file.string() + ": OpenCV cannot open this video (codec or container not "
                                      "supported by its FFmpeg back end?)");
  }
  count_ = static_cast<std::int64_t>(impl_->cap.get(cv::CAP_PROP_FRAME_COUNT));
  fps_ = impl_->cap.get(cv::CAP_PROP_FPS);
  if (!(fps_ > 0 && fps_ < 10000)) fps_ = 0;
  if (count_ < 0) count_ = 0;
}

VideoSource::~VideoSource() = default;

bool VideoSource::next(cv::Mat& image, std::optional<std::int64_t>& position_ns) {
  if (!impl_->cap.read(image) || image.empty()) return false;
  const double ms = impl_->cap.get(cv::CAP_PROP_POS_MSEC);
  position_ns.reset();
  if (ms >= 0 && std::isfinite(ms)) position_ns = static_cast<std::int64_t>(std::llround(ms * 1e6));
  return true;
}

cv::Mat read_image(const fs::path& file, bool grey) {
  cv::Mat img = cv::imread(file.string(), grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_UNCHANGED);
  if (img.empty()) throw ImportError(file.string() + ": not an image OpenCV can decode");
  if (img.depth() != CV_8U) {
    // 16-bit PNGs (depth cameras, some machine-vision cameras): scale to 8 bits.
    double lo = 0, hi = 0;
    cv::minMaxLoc(img.reshape(1), &lo, &hi);
    img.convertTo(img, CV_8U, hi > 255.0 ? 255.0 / hi : 1.0);
  }
  if (img.channels() == 4) cv::cvtColor(img, img, cv::COLOR_BGRA2BGR);
  if (img.channels() != 1 && img.channels() != 3) {
    throw ImportError(file.string() + ": " + std::to_string(img.channels()) +
                      " channels (expected grey or colour)");
  }
  return img;
}

}  // namespace furrow::importer
