// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: the dataset readers (plugins/io/dataset.cpp, instrumented in the fuzz build) on
// arbitrary files. The first byte picks the file, the rest is its content, written into a
// scratch dataset folder that holds one real 2x2 PNG (down/000000.png):
//   0 dataset.yaml -> read_dataset_info      1 down/timestamps.csv -> ImageStreamReader
//   2 groundtruth.tum, 3 servo.csv, 4 actuators.csv -> RecordStreamReader
// Besides crashes and sanitizer reports (signed overflow included): only Status errors come out,
// each naming the file; the stamps a reader hands out strictly increase; a ground-truth heading is
// in (-pi, pi]; every value is finite; a ground-truth stamp printed by format_tum_time parses back to itself.
// Seeds in fuzz_corpus/dataset/ (first byte '0'..'4' works too); see docs/testing.md.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "io/dataset.hpp"

namespace {

namespace fs = std::filesystem;
namespace io = furrow::io;

void check(bool ok) {
  if (!ok) std::abort();
}

const fs::path& scratch() {
  static const fs::path dir = [] {
    const fs::path base = fs::exists("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    fs::path d = base / ("furrow_fuzz_dataset_" + std::to_string(::getpid()));
    fs::create_directories(d / "down");
    cv::imwrite((d / "down" / "000000.png").string(), cv::Mat(2, 2, CV_8UC1, cv::Scalar(7)));
    return d;
  }();
  return dir;
}

void write_file(const fs::path& p, const std::uint8_t* data, std::size_t size) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
}

bool names(const furrow::Status& s, const fs::path& file) {
  return s.message().find(file.string()) != std::string::npos;
}

void check_stamp_round_trip(std::int64_t stamp) {
  const std::optional<std::int64_t> back = io::parse_tum_time(io::format_tum_time(stamp));
  check(back && *back == stamp);
}

void images(const std::uint8_t* data, std::size_t size, bool skip_corrupt) {
  const fs::path file = scratch() / "down" / "timestamps.csv";
  write_file(file, data, size);
  io::ImageStreamReader reader;
  io::ImageStreamReader::Options options;
  options.skip_corrupt = skip_corrupt;
  furrow::Status s = reader.open(scratch(), "down", options);
  if (!s.is_ok()) return;
  std::optional<std::int64_t> last;
  for (int i = 0; i < 100000; ++i) {
    std::int64_t stamp = 0, index = 0;
    cv::Mat image;
    s = reader.next(stamp, index, image);
    if (s.is_end_of_stream()) return;
    if (!s.is_ok()) {
      check(!s.message().empty());
      return;
    }
    check(!image.empty());
    check(!last || stamp > *last);
    last = stamp;
  }
}

void records(const std::uint8_t* data, std::size_t size, io::RecordStreamReader::Kind kind,
             const char* name) {
  const fs::path file = scratch() / name;
  write_file(file, data, size);
  io::RecordStreamReader reader;
  furrow::Status s = reader.open(file, kind);
  check(s.is_ok());
  std::optional<std::int64_t> last;
  for (;;) {
    std::int64_t stamp = 0;
    furrow::msg::Pose2D pose;
    furrow::msg::ServoCommand servo;
    furrow::msg::ActuatorCommand cmd;
    s = reader.next(stamp, &pose, &servo, &cmd);
    if (s.is_end_of_stream()) return;
    if (!s.is_ok()) {
      check(names(s, file));
      return;
    }
    check(!last || stamp > *last);
    last = stamp;
    if (kind == io::RecordStreamReader::Kind::kGroundtruth) {
      check_stamp_round_trip(stamp);  // groundtruth.tum holds TUM times, the CSVs int64 ns
      check(std::isfinite(pose.x) && std::isfinite(pose.y));
      check(pose.theta > -M_PI && pose.theta <= M_PI);
    } else if (kind == io::RecordStreamReader::Kind::kServo) {
      check(std::isfinite(servo.pan_angle) && std::isfinite(servo.applied_pan_angle));
    } else {
      for (double v : {cmd.left_clutch, cmd.right_clutch, cmd.main_clutch, cmd.brake, cmd.throttle})
        check(std::isfinite(v));
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const int which = data[0] % 8;
  ++data;
  --size;
  using Kind = io::RecordStreamReader::Kind;
  switch (which % 5) {
    case 0: {
      write_file(scratch() / "dataset.yaml", data, size);
      std::string error;
      const std::optional<io::DatasetInfo> info = io::read_dataset_info(scratch(), &error);
      if (!info) check(error.find("dataset.yaml") != std::string::npos);
      break;
    }
    case 1:
      images(data, size, which >= 5);  // '1' fails at a missing image, '6' skips it
      break;
    case 2:
      records(data, size, Kind::kGroundtruth, "groundtruth.tum");
      break;
    case 3:
      records(data, size, Kind::kServo, "servo.csv");
      break;
    case 4:
      records(data, size, Kind::kActuators, "actuators.csv");
      break;
  }
  return 0;
}
