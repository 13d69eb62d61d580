// SPDX-License-Identifier: Apache-2.0
#pragma once
// Where the frames of an outside recording come from: a folder of images (sorted the way a person
// numbers them: test2.png before test10.png), an explicit list file, or a video file.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace furrow::importer {

// Natural order: runs of digits compare as numbers ("test2" < "test10" < "test100"), the rest
// character by character; equal numbers with more leading zeros sort after ("07" after "7").
bool natural_less(const std::string& a, const std::string& b);

// The last run of digits in a file name's stem, with a fraction if it has one
// ("1305031102.175304.png" -> "1305031102.175304", "test334.png" -> "334"); nullopt if none.
std::optional<std::string> number_in_name(const std::string& filename);

// One frame to import.
struct FrameRef {
  std::filesystem::path file;   // image file (empty for video frames)
  std::int64_t video_index = -1;
  std::optional<std::int64_t> stamp_ns;  // known from the source (video position, list file)
  std::string name;             // file name, or "frame N" for video
};

// The image files of `dir` with one of the usual image extensions (png, jpg, jpeg, bmp, tif,
// tiff, pgm, ppm; any case) or matching the glob `pattern` ("*.png", "left_*.jpg"), in natural
// order. Throws ImportError when the folder is missing or holds no image.
std::vector<FrameRef> list_image_folder(const std::filesystem::path& dir,
                                        const std::string& pattern = "");

// A list file: one image path per line (relative paths from the list's folder), blank lines and
// `#` comments skipped; a missing image is an error naming the list's line.
std::vector<FrameRef> read_image_list(const std::filesystem::path& list);

// Frames of a video (OpenCV's FFmpeg back end), read on demand.
class VideoSource {
 public:
  // Opens `file`; throws ImportError if OpenCV cannot decode it.
  explicit VideoSource(const std::filesystem::path& file);
  ~VideoSource();
  // Frame count and rate as the container states them (0 if unknown).
  std::int64_t frame_count() const { return count_; }
  double fps() const { return fps_; }
  // The next frame and its container position in ns (nullopt when the container gives none);
  // false at the end.
  bool next(cv::Mat& image, std::optional<std::int64_t>& position_ns);
  const std::filesystem::path& file() const { return file_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path file_;
  std::int64_t count_ = 0;
  double fps_ = 0;
};

// Reads one image (any depth of 8-bit grey or colour); throws ImportError naming the file.
cv::Mat read_image(const std::filesystem::path& file, bool grey);

}  // namespace furrow::importer
