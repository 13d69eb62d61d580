// SPDX-License-Identifier: Apache-2.0
#pragma once
// Furrow dataset folders: streaming writer and readers (docs/dataset.md).
//
// Layout:
//   dataset.yaml                  streams, camera mountings, station pose, scenario, seed
//   calib/<name>.yaml             OpenCV FileStorage YAML (image_width, image_height,
//                                 camera_matrix, distortion_coefficients; stereo adds baseline,
//                                 R, T)
//   down/000000.png ...           lossless PNG, 8-bit grey or BGR, + down/timestamps.csv
//   front/, stereo/left/, stereo/right/   the same
//   groundtruth.tum               `t x y z qx qy qz qw`, t in seconds with 9 decimals (exact ns)
//   servo.csv                     stamp_ns,pan_angle,applied_pan_angle
//   actuators.csv                 stamp_ns,left_clutch,right_clutch,main_clutch,brake,throttle,gear
//
// Streaming: the writer keeps one open file per stream and nothing else; a reader keeps one line
// of its timestamp/CSV file and decodes one image at a time. Numbers are written with 17
// significant digits so doubles round-trip exactly; stamps are exact int64 ns.
//
// Atomicity: DatasetWriter writes into `<dir>.partial` (a sibling, same file system) and renames
// it to `<dir>` in finish(). A process killed midway leaves only `<dir>.partial`, which has no
// dataset.yaml (it is written last), so it never looks like a complete dataset.
//
// Thread safety: writer and readers are single-threaded values; distinct instances are
// independent.
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "furrow/msg/estimate.hpp"
#include "furrow/output_file.hpp"
#include "furrow/status.hpp"

namespace furrow::io {

// Stream names as used in folder names, dataset.yaml and ImageFrame::camera.
inline constexpr const char* kDown = "down";
inline constexpr const char* kFront = "front";
inline constexpr const char* kStereo = "stereo";
inline constexpr const char* kGroundtruth = "groundtruth";
inline constexpr const char* kServo = "servo";
inline constexpr const char* kActuators = "actuators";
// Every stream name a dataset may hold.
const std::vector<std::string>& all_stream_names();

// Pinhole calibration in OpenCV FileStorage form. Stereo files set `stereo`.
struct CameraCalibration {
  int width = 0, height = 0;
  cv::Matx33d camera_matrix = cv::Matx33d::eye();
  std::vector<double> distortion = std::vector<double>(5, 0.0);  // k1 k2 p1 p2 k3
  bool stereo = false;
  double baseline_m = 0.0;
  cv::Matx33d R = cv::Matx33d::eye();  // right camera from left camera: x_r = R x_l + T
  cv::Vec3d T{0, 0, 0};
};
Status save_calibration(const CameraCalibration& c, const std::filesystem::path& path);
std::optional<CameraCalibration> load_calibration(const std::filesystem::path& path,
                                                  std::string* error = nullptr);

// Rigid camera mounting on the vehicle body (x forward, y left, z up, origin at the axle centre
// on the ground): position, then pitch down from horizontal and yaw left (see
// sim/render/camera_model.hpp camera_mount()).
struct CameraMounting {
  double x = 0, y = 0, z = 0;
  double pitch_down_rad = 0, yaw_rad = 0;
};

struct StationInfo {
  double x = 0, y = 0, theta = 0;  // world pose of the pan axis (thesis: field corner = origin)
  double mount_height_m = 1.0;
  double baseline_m = 0.4;
};

struct StreamInfo {
  std::string name;
  std::string kind;  // image, image_pair, pose, servo, actuators
  double rate_hz = 0;
  std::int64_t count = 0;
};

// What dataset.yaml says besides the streams (which the writer fills itself).
struct DatasetInfo {
  std::string name;
  std::string scenario;  // file the dataset was generated from, if any
  std::uint64_t seed = 0;
  std::string generator = "furrow";
  std::string source;  // where the data came from (furrow import: the recording), free text
  // The frames' description written to dataset.yaml; "" = Furrow's simulated field.
  std::string frames;
  std::map<std::string, CameraMounting> cameras;  // by stream name
  std::optional<StationInfo> station;
  std::vector<StreamInfo> streams;  // filled by DatasetWriter::finish / read_dataset_info
};
// Reads <dir>/dataset.yaml.
std::optional<DatasetInfo> read_dataset_info(const std::filesystem::path& dir,
                                             std::string* error = nullptr);

// Streaming writer. Each stream's stamps must increase strictly.
class DatasetWriter {
 public:
  DatasetWriter() = default;
  ~DatasetWriter();  // abort()s if finish() was not called
  DatasetWriter(const DatasetWriter&) = delete;
  DatasetWriter& operator=(const DatasetWriter&) = delete;

  // Creates `<dir>.partial`. Fails if `dir` exists and !overwrite (overwrite replaces it at
  // finish()). A stale `<dir>.partial` from an earlier crash is removed.
  Status open(const std::filesystem::path& dir, bool overwrite);
  // `stream` is "down" or "front"; index is the running frame number.
  Status write_image(const std::string& stream, std::int64_t stamp, const cv::Mat& image);
  Status write_stereo(std::int64_t stamp, const cv::Mat& left, const cv::Mat& right);
  Status write_groundtruth(std::int64_t stamp, const msg::Pose2D& pose);
  Status write_servo(std::int64_t stamp, const msg::ServoCommand& servo);
  Status write_actuators(std::int64_t stamp, const msg::ActuatorCommand& cmd);
  // Writes calib/<name>.yaml (name: down, front, stereo).
  Status write_calibration(const std::string& name, const CameraCalibration& calib);
  // Copies every *.yaml of `calib_dir` into calib/.
  Status copy_calibration(const std::filesystem::path& calib_dir);
  // Closes the streams, writes dataset.yaml and renames the folder into place.
  Status finish(DatasetInfo info);
  // Removes the temporary folder (nothing is left behind).
  void abort();
  // A failed run: closes the streams and writes dataset.yaml, but leaves the folder as
  // `<dir>.partial` (a complete dataset of what was recorded; an earlier `<dir>` is not replaced).
  Status keep_partial(DatasetInfo info);

  bool is_open() const { return open_; }
  const std::filesystem::path& temp_dir() const { return tmp_; }
  std::int64_t count(const std::string& stream) const;

 private:
  struct Stream {
    OutputFile file;  // whole lines on disk within a fraction of a second (crash, SIGKILL)
    std::string kind;
    std::int64_t count = 0;
    std::int64_t first = 0, last = 0;
  };
  Status begin(const std::string& name, const std::string& kind, const std::filesystem::path& rel,
               const char* header, std::int64_t stamp, Stream*& s);
  Status close_and_describe(DatasetInfo info);  // streams closed, dataset.yaml in the temp folder
  Status write_png(const std::filesystem::path& rel_folder, std::int64_t index,
                   const cv::Mat& image);

  bool open_ = false;
  bool overwrite_ = false;
  std::filesystem::path dir_, tmp_;
  std::map<std::string, Stream> streams_;
  std::vector<std::string> order_;  // first-write order
};

// Exact decimal seconds "123.456789012" <-> ns.
std::string format_tum_time(std::int64_t stamp_ns);
std::optional<std::int64_t> parse_tum_time(const std::string& text);
// One TUM line for a planar pose (z = 0, yaw quaternion), 17 significant digits.
std::string format_tum_line(std::int64_t stamp_ns, double x, double y, double theta);

// Reads one image stream lazily: a line of timestamps.csv and one PNG per next().
class ImageStreamReader {
 public:
  struct Options {
    bool skip_corrupt = false;  // count and skip missing/undecodable images instead of failing
    // Images decoded ahead of next() on the reader's own thread (0: decoded inside next()). The
    // rows are still read and checked in order on the caller's thread, errors still surface at
    // the frame they belong to, and memory holds at most this many decoded frames.
    int prefetch = 0;
  };
  ImageStreamReader();
  ~ImageStreamReader();
  ImageStreamReader(ImageStreamReader&&) noexcept;
  ImageStreamReader& operator=(ImageStreamReader&&) noexcept;
  // Checks that <dir>/<folder>/timestamps.csv exists and has at least as many rows as the folder
  // has PNG files (counts lines and directory entries, reads no image).
  Status open(const std::filesystem::path& dir, const std::string& folder, Options options);
  // Next frame; returns end_of_stream() after the last. Errors name file and frame.
  Status next(std::int64_t& stamp, std::int64_t& index, cv::Mat& image);
  // Stamp of the next row without waiting for its image; nullopt at the end or on a bad row
  // (next() then reports it).
  std::optional<std::int64_t> peek_stamp();
  std::int64_t skipped() const { return skipped_; }
  std::int64_t rows() const { return rows_; }

  // One image read from disk: the pixels, or what is wrong with the file.
  struct Decoded {
    cv::Mat image;
    std::string problem;
  };

 private:
  class Decoder;  // the prefetch thread
  struct Pending {
    std::int64_t index = 0, stamp = 0;
    int line_no = 0;
    std::shared_future<Decoded> decoded;  // valid() only with prefetch
  };
  struct Source {  // what decoding a row needs, copied into each prefetch task
    std::filesystem::path dir;
    std::string folder, stamps_name;
  };
  Status read_row();
  void fill();
  static Decoded decode(const Source& src, const Pending& row);

  std::filesystem::path dir_, stamps_path_;
  std::string folder_;
  Options options_;
  std::ifstream file_;
  int line_no_ = 0;
  std::int64_t rows_ = 0;
  bool have_row_ = false, at_end_ = false;
  Status row_status_;
  std::int64_t row_index_ = 0, row_stamp_ = 0;
  std::optional<std::int64_t> last_stamp_;
  std::int64_t skipped_ = 0;
  Source source_;
  std::deque<Pending> ahead_;
  std::unique_ptr<Decoder> decoder_;
};

// Reads a line-based record file (groundtruth.tum, servo.csv, actuators.csv) lazily.
class RecordStreamReader {
 public:
  enum class Kind { kGroundtruth, kServo, kActuators };
  Status open(const std::filesystem::path& file, Kind kind);
  std::optional<std::int64_t> peek_stamp();
  // Fills the member matching the kind.
  Status next(std::int64_t& stamp, msg::Pose2D* pose, msg::ServoCommand* servo,
              msg::ActuatorCommand* cmd);

 private:
  Status read_row();
  std::filesystem::path path_;
  Kind kind_ = Kind::kGroundtruth;
  std::ifstream file_;
  int line_no_ = 0;
  bool have_row_ = false, at_end_ = false;
  Status row_status_;
  std::int64_t stamp_ = 0;
  std::vector<double> values_;
  std::optional<std::int64_t> last_stamp_;
};

}  // namespace furrow::io
