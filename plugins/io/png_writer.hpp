// SPDX-License-Identifier: Apache-2.0
#pragma once
// Writes the dataset PNGs (8-bit grey or BGR, the only kinds a dataset stores) with libdeflate
// and the "Up" row filter: any PNG reader opens them, and decoding them is cheap (Up undoes with
// one vector add per row, where the Average/Paeth filters libpng's encoder picks undo one byte
// at a time; on the field-test frames that unfiltering was 7.5 % of a replay's CPU). The files
// are 2-5 % larger than cv::imwrite's at the same level, and encoding is several times faster.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace furrow::io {

class PngWriter {
 public:
  // level: libdeflate compression level 1 (fastest) .. 12 (smallest).
  explicit PngWriter(int level = 1);
  ~PngWriter();
  PngWriter(PngWriter&&) noexcept;
  PngWriter& operator=(PngWriter&&) noexcept;

  // PNG bytes of a CV_8UC1 or CV_8UC3 (BGR) image; false for any other type or an empty image.
  bool encode(const cv::Mat& image, std::vector<std::uint8_t>& png);
  // encode() to `path` (written in full, then closed); the error names the file.
  bool write(const std::filesystem::path& path, const cv::Mat& image, std::string* error);

 private:
  struct Deflater;
  std::unique_ptr<Deflater> deflater_;
  std::vector<std::uint8_t> filtered_, idat_, png_;
};

}  // namespace furrow::io
