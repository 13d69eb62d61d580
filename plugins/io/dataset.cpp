// SPDX-License-Identifier: Apache-2.0
#include "io/dataset.hpp"

#include "furrow/graph.hpp"
#include "io/png_reader.hpp"
#include "io/png_writer.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <pthread.h>
#include <thread>
#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace fs = std::filesystem;

namespace furrow::io {

const std::vector<std::string>& all_stream_names() {
  static const std::vector<std::string> kNames = {kDown,        kFront, kStereo,
                                                  kGroundtruth, kServo, kActuators};
  return kNames;
}

namespace {

std::string num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string image_name(std::int64_t index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%06lld.png", static_cast<long long>(index));
  return buf;
}

bool parse_int64(const std::string& s, std::int64_t& out) {
  if (s.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (errno != 0 || end == s.c_str() || *end != '\0') return false;
  out = v;
  return true;
}

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0' || !std::isfinite(v)) return false;
  out = v;
  return true;
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  std::string w;
  while (is >> w) out.push_back(w);
  return out;
}

// Text from a data file quoted in an error: at most 80 characters, so a 10 MB line (a broken or
// hostile file) gives a readable one-line message instead of 10 MB on stderr.
std::string excerpt(const std::string& text) {
  constexpr std::size_t kMax = 80;
  if (text.size() <= kMax) return text;
  return text.substr(0, kMax) + "... (" + std::to_string(text.size()) + " characters)";
}

bool blank_or_comment(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (c != ' ' && c != '\t' && c != '\r') return false;
  }
  return true;
}

}  // namespace

// ------------------------------------------------------------------------------------------------
// Calibration

Status save_calibration(const CameraCalibration& c, const fs::path& path) {
  try {
    cv::FileStorage fsw(path.string(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!fsw.isOpened()) return Status::error("cannot write calibration '" + path.string() + "'");
    fsw << "image_width" << c.width << "image_height" << c.height;
    fsw << "camera_matrix" << cv::Mat(c.camera_matrix);
    cv::Mat d(1, static_cast<int>(c.distortion.size()), CV_64F);
    for (std::size_t i = 0; i < c.distortion.size(); ++i)
      d.at<double>(0, static_cast<int>(i)) = c.distortion[i];
    fsw << "distortion_coefficients" << d;
    if (c.stereo) {
      fsw << "baseline" << c.baseline_m;
      fsw << "R" << cv::Mat(c.R);
      fsw << "T" << cv::Mat(c.T);
    }
    fsw.release();
  } catch (const cv::Exception& e) {
    return Status::error("cannot write calibration '" + path.string() + "': " + e.what());
  }
  return Status::ok();
}

std::optional<CameraCalibration> load_calibration(const fs::path& path, std::string* error) {
  auto fail = [&](const std::string& m) -> std::optional<CameraCalibration> {
    if (error) *error = path.string() + ": " + m;
    return std::nullopt;
  };
  try {
    cv::FileStorage f(path.string(), cv::FileStorage::READ);
    if (!f.isOpened()) return fail("cannot open calibration file");
    CameraCalibration c;
    f["image_width"] >> c.width;
    f["image_height"] >> c.height;
    cv::Mat k, d;
    f["camera_matrix"] >> k;
    f["distortion_coefficients"] >> d;
    if (c.width <= 0 || c.height <= 0)
      return fail("image_width/image_height missing or not positive");
    if (k.rows != 3 || k.cols != 3) return fail("camera_matrix must be 3x3");
    k.convertTo(k, CV_64F);
    c.camera_matrix = cv::Matx33d(k.ptr<double>());
    if (!d.empty()) {
      d.convertTo(d, CV_64F);
      d = d.reshape(1, 1);
      c.distortion.assign(d.ptr<double>(), d.ptr<double>() + d.cols);
    }
    if (!f["baseline"].empty()) {
      c.stereo = true;
      f["baseline"] >> c.baseline_m;
      cv::Mat r, t;
      f["R"] >> r;
      f["T"] >> t;
      if (r.rows == 3 && r.cols == 3) {
        r.convertTo(r, CV_64F);
        c.R = cv::Matx33d(r.ptr<double>());
      }
      if (t.total() == 3) {
        t.convertTo(t, CV_64F);
        c.T = cv::Vec3d(t.ptr<double>());
      }
    }
    return c;
  } catch (const cv::Exception& e) {
    return fail(std::string("not a readable FileStorage file: ") + e.what());
  }
}

// ------------------------------------------------------------------------------------------------
// dataset.yaml

std::optional<DatasetInfo> read_dataset_info(const fs::path& dir, std::string* error) {
  const fs::path p = dir / "dataset.yaml";
  try {
    std::ifstream in(p);
    if (!in) throw std::runtime_error("cannot read the file");
    std::stringstream text;
    text << in.rdbuf();
    // The shared duplicate-key check (furrow/graph.hpp): a second `station:` must not be ignored.
    if (const auto dups = duplicate_yaml_keys(text.str(), p.string()); !dups.empty()) {
      if (error) *error = dups.front().str();
      return std::nullopt;
    }
    YAML::Node y = YAML::Load(text.str());
    DatasetInfo info;
    if (y["name"]) info.name = y["name"].as<std::string>();
    if (y["scenario"]) info.scenario = y["scenario"].as<std::string>();
    if (y["seed"]) info.seed = y["seed"].as<std::uint64_t>();
    if (y["generator"]) info.generator = y["generator"].as<std::string>();
    if (y["source"]) info.source = y["source"].as<std::string>();
    if (y["frames"]) info.frames = y["frames"].as<std::string>();
    for (const auto& s : y["streams"]) {
      StreamInfo si;
      si.name = s["name"].as<std::string>();
      si.kind = s["kind"].as<std::string>("");
      si.rate_hz = s["rate_hz"].as<double>(0.0);
      si.count = s["count"].as<std::int64_t>(0);
      info.streams.push_back(si);
    }
    for (const auto& kv : y["cameras"]) {
      CameraMounting m;
      const YAML::Node pos = kv.second["position_body"];
      if (pos && pos.size() == 3) {
        m.x = pos[0].as<double>();
        m.y = pos[1].as<double>();
        m.z = pos[2].as<double>();
      }
      m.pitch_down_rad = kv.second["pitch_down_rad"].as<double>(0.0);
      m.yaw_rad = kv.second["yaw_rad"].as<double>(0.0);
      info.cameras[kv.first.as<std::string>()] = m;
    }
    if (const YAML::Node st = y["station"]) {
      StationInfo s;
      s.x = st["x"].as<double>(0.0);
      s.y = st["y"].as<double>(0.0);
      s.theta = st["theta"].as<double>(0.0);
      s.mount_height_m = st["mount_height_m"].as<double>(1.0);
      s.baseline_m = st["baseline_m"].as<double>(0.4);
      for (double v : {s.x, s.y, s.theta, s.mount_height_m, s.baseline_m}) {
        if (!std::isfinite(v)) throw std::runtime_error("station: values must be finite numbers");
      }
      if (!(s.baseline_m > 0)) throw std::runtime_error("station: baseline_m must be > 0");
      info.station = s;
    }
    for (const auto& [name, m] : info.cameras) {
      for (double v : {m.x, m.y, m.z, m.pitch_down_rad, m.yaw_rad}) {
        if (!std::isfinite(v)) {
          throw std::runtime_error("camera '" + name + "': values must be finite numbers");
        }
      }
    }
    for (const auto& si : info.streams) {
      if (si.count < 0 || !std::isfinite(si.rate_hz) || si.rate_hz < 0) {
        throw std::runtime_error("stream '" + si.name + "': count and rate_hz must be >= 0");
      }
    }
    return info;
  } catch (const std::exception& e) {
    if (error) *error = p.string() + ": " + e.what();
    return std::nullopt;
  }
}

// ------------------------------------------------------------------------------------------------
// Writer

DatasetWriter::~DatasetWriter() {
  if (open_) abort();
}

Status DatasetWriter::open(const fs::path& dir, bool overwrite) {
  if (open_) return Status::error("dataset writer already open on '" + dir_.string() + "'");
  dir_ = dir;
  overwrite_ = overwrite;
  std::error_code ec;
  if (fs::exists(dir_, ec) && !overwrite) {
    return Status::error("'" + dir_.string() +
                         "' already exists (use --force / overwrite to replace it)");
  }
  tmp_ = dir_;
  tmp_ += ".partial";
  fs::remove_all(tmp_, ec);
  if (!fs::create_directories(tmp_, ec) || ec) {
    return Status::error("cannot create '" + tmp_.string() + "': " + ec.message());
  }
  fs::create_directories(tmp_ / "calib", ec);
  streams_.clear();
  order_.clear();
  open_ = true;
  return Status::ok();
}

Status DatasetWriter::begin(const std::string& name, const std::string& kind, const fs::path& rel,
                            const char* header, std::int64_t stamp, Stream*& s) {
  if (!open_) return Status::error("dataset writer is not open");
  auto it = streams_.find(name);
  if (it == streams_.end()) {
    Stream st;
    st.kind = kind;
    std::error_code ec;
    fs::create_directories((tmp_ / rel).parent_path(), ec);
    if (Status o = st.file.open_in_place(tmp_ / rel); !o) return o;
    if (header) st.file.write_line(header);
    it = streams_.emplace(name, std::move(st)).first;
    order_.push_back(name);
  } else if (stamp <= it->second.last) {
    return Status::error("stream '" + name + "': stamp " + std::to_string(stamp) +
                         " ns is not after the previous " + std::to_string(it->second.last) +
                         " ns");
  }
  s = &it->second;
  if (s->count == 0) s->first = stamp;
  s->last = stamp;
  return Status::ok();
}

Status DatasetWriter::write_png(const fs::path& rel_folder, std::int64_t index,
                                const cv::Mat& image) {
  if (image.empty()) return Status::error("empty image for '" + rel_folder.string() + "'");
  if (image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    return Status::error("'" + rel_folder.string() + "': only 8-bit grey or BGR images are stored");
  }
  const fs::path p = tmp_ / rel_folder / image_name(index);
  // libdeflate level 1 with the Up filter (png_writer.hpp): lossless, fast to write and to read.
  thread_local PngWriter png(1);
  std::string error;
  if (!png.write(p, image, &error)) return Status::error(error);
  return Status::ok();
}

Status DatasetWriter::write_image(const std::string& stream, std::int64_t stamp,
                                  const cv::Mat& image) {
  if (stream != kDown && stream != kFront) {
    return Status::error("unknown image stream '" + stream + "' (expected down or front)");
  }
  Stream* s = nullptr;
  Status st =
      begin(stream, "image", fs::path(stream) / "timestamps.csv", "index,stamp_ns", stamp, s);
  if (!st) return st;
  st = write_png(stream, s->count, image);
  if (!st) return st;
  s->file.write_line(std::to_string(s->count) + "," + std::to_string(stamp));
  ++s->count;
  return s->file.status();
}

Status DatasetWriter::write_stereo(std::int64_t stamp, const cv::Mat& left, const cv::Mat& right) {
  Stream* s = nullptr;
  Status st = begin(kStereo, "image_pair", fs::path("stereo") / "left" / "timestamps.csv",
                    "index,stamp_ns", stamp, s);
  if (!st) return st;
  // The right stream shares the pair's index and stamp; its own timestamps file is kept so each
  // folder is a self-contained image sequence.
  Stream* r = nullptr;
  auto it = streams_.find("stereo/right");
  if (it == streams_.end()) {
    Stream rs;
    rs.kind = "internal";
    if (Status o = rs.file.open_in_place(tmp_ / "stereo" / "right" / "timestamps.csv"); !o) return o;
    rs.file.write_line("index,stamp_ns");
    it = streams_.emplace("stereo/right", std::move(rs)).first;
  }
  r = &it->second;
  std::error_code ec;
  fs::create_directories(tmp_ / "stereo" / "right", ec);
  st = write_png(fs::path("stereo") / "left", s->count, left);
  if (!st) return st;
  st = write_png(fs::path("stereo") / "right", s->count, right);
  if (!st) return st;
  const std::string row = std::to_string(s->count) + "," + std::to_string(stamp);
  s->file.write_line(row);
  r->file.write_line(row);
  ++s->count;
  if (Status w = s->file.status(); !w) return w;
  return r->file.status();
}

std::string format_tum_time(std::int64_t stamp_ns) {
  const bool neg = stamp_ns < 0;
  const unsigned long long a = neg ? 0ULL - static_cast<unsigned long long>(stamp_ns)
                                   : static_cast<unsigned long long>(stamp_ns);
  char buf[48];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", neg ? "-" : "", a / 1000000000ULL,
                a % 1000000000ULL);
  return buf;
}

std::optional<std::int64_t> parse_tum_time(const std::string& text) {
  // |t| up to kMaxStampSeconds: sec * 1e9 + ns must stay inside int64 (it overflowed, found by
  // fuzz_dataset), with room left for a stamp plus a duration.
  std::string s = text;
  bool neg = false;
  if (!s.empty() && (s[0] == '-' || s[0] == '+')) {
    neg = s[0] == '-';
    s = s.substr(1);
  }
  const auto dot = s.find('.');
  std::string ip = s.substr(0, dot), fp = dot == std::string::npos ? "" : s.substr(dot + 1);
  if (ip.empty() && fp.empty()) return std::nullopt;
  for (char c : ip + fp) {
    if (c < '0' || c > '9') {
      // Not plain decimal (e.g. 1e9): fall back to double seconds.
      double d = 0;
      Timestamp t = 0;
      if (!parse_double(text, d) || !seconds_to_ns(d, t)) return std::nullopt;
      return t;
    }
  }
  if (fp.size() > 9) fp = fp.substr(0, 9);  // sub-ns digits cannot be represented
  while (fp.size() < 9) fp.push_back('0');
  std::int64_t sec = 0, ns = 0;
  if (!ip.empty() && !parse_int64(ip, sec)) return std::nullopt;
  if (!parse_int64(fp, ns)) return std::nullopt;
  if (static_cast<double>(sec) > kMaxStampSeconds) return std::nullopt;  // int64 ns overflow
  const std::int64_t v = sec * 1000000000LL + ns;
  return neg ? -v : v;
}

std::string format_tum_line(std::int64_t stamp_ns, double x, double y, double theta) {
  return format_tum_time(stamp_ns) + " " + num(x) + " " + num(y) + " 0 0 0 " +
         num(std::sin(0.5 * theta)) + " " + num(std::cos(0.5 * theta));
}

Status DatasetWriter::write_groundtruth(std::int64_t stamp, const msg::Pose2D& pose) {
  Stream* s = nullptr;
  Status st = begin(kGroundtruth, "pose", "groundtruth.tum", "# t x y z qx qy qz qw", stamp, s);
  if (!st) return st;
  s->file.write_line(format_tum_line(stamp, pose.x, pose.y, pose.theta));
  ++s->count;
  return s->file.status();
}

Status DatasetWriter::write_servo(std::int64_t stamp, const msg::ServoCommand& servo) {
  Stream* s = nullptr;
  Status st = begin(kServo, "servo", "servo.csv", "stamp_ns,pan_angle,applied_pan_angle", stamp, s);
  if (!st) return st;
  s->file.write_line(std::to_string(stamp) + "," + num(servo.pan_angle) + "," +
                     num(servo.applied_pan_angle));
  ++s->count;
  return s->file.status();
}

Status DatasetWriter::write_actuators(std::int64_t stamp, const msg::ActuatorCommand& c) {
  Stream* s = nullptr;
  Status st = begin(kActuators, "actuators", "actuators.csv",
                    "stamp_ns,left_clutch,right_clutch,main_clutch,brake,throttle,gear", stamp, s);
  if (!st) return st;
  s->file.write_line(std::to_string(stamp) + "," + num(c.left_clutch) + "," +
                     num(c.right_clutch) + "," + num(c.main_clutch) + "," + num(c.brake) + "," +
                     num(c.throttle) + "," + std::to_string(c.gear));
  ++s->count;
  return s->file.status();
}

Status DatasetWriter::write_calibration(const std::string& name, const CameraCalibration& calib) {
  if (!open_) return Status::error("dataset writer is not open");
  return save_calibration(calib, tmp_ / "calib" / (name + ".yaml"));
}

Status DatasetWriter::copy_calibration(const fs::path& calib_dir) {
  if (!open_) return Status::error("dataset writer is not open");
  std::error_code ec;
  if (!fs::is_directory(calib_dir, ec)) {
    return Status::error("calibration folder '" + calib_dir.string() + "' does not exist");
  }
  for (const auto& e : fs::directory_iterator(calib_dir, ec)) {
    if (e.path().extension() != ".yaml") continue;
    fs::copy_file(e.path(), tmp_ / "calib" / e.path().filename(),
                  fs::copy_options::overwrite_existing, ec);
    if (ec) return Status::error("cannot copy '" + e.path().string() + "': " + ec.message());
  }
  return Status::ok();
}

std::int64_t DatasetWriter::count(const std::string& stream) const {
  auto it = streams_.find(stream);
  return it == streams_.end() ? 0 : it->second.count;
}

Status DatasetWriter::finish(DatasetInfo info) {
  if (Status st = close_and_describe(std::move(info)); !st) return st;
  std::error_code ec;
  if (fs::exists(dir_, ec)) {
    if (!overwrite_) {
      abort();
      return Status::error("'" + dir_.string() + "' appeared while writing; not replaced");
    }
    fs::remove_all(dir_, ec);
    if (ec) {
      abort();
      return Status::error("cannot remove old '" + dir_.string() + "': " + ec.message());
    }
  }
  if (dir_.has_parent_path()) fs::create_directories(dir_.parent_path(), ec);
  fs::rename(tmp_, dir_, ec);
  if (ec) {
    abort();
    return Status::error("cannot rename '" + tmp_.string() + "' to '" + dir_.string() +
                         "': " + ec.message());
  }
  streams_.clear();
  open_ = false;
  return Status::ok();
}

Status DatasetWriter::keep_partial(DatasetInfo info) {
  if (!open_) return Status::ok();
  Status st = close_and_describe(std::move(info));
  streams_.clear();
  open_ = false;
  return st;
}

Status DatasetWriter::close_and_describe(DatasetInfo info) {
  if (!open_) return Status::error("dataset writer is not open");
  Status result = Status::ok();
  for (auto& [name, s] : streams_) {
    if (Status st = s.file.close(); !st)
      result = Status::error("writing stream '" + name + "' in '" + tmp_.string() + "' failed: " +
                             st.message());
  }
  if (!result) {
    abort();
    return result;
  }
  info.streams.clear();
  for (const auto& name : order_) {
    const Stream& s = streams_.at(name);
    StreamInfo si;
    si.name = name;
    si.kind = s.kind;
    si.count = s.count;
    si.rate_hz =
        s.count > 1 ? static_cast<double>(s.count - 1) / to_seconds(s.last - s.first) : 0.0;
    info.streams.push_back(si);
  }
  YAML::Emitter y;
  y.SetDoublePrecision(15);
  y << YAML::Comment("Furrow dataset (docs/dataset.md)");
  y << YAML::BeginMap;
  y << YAML::Key << "format" << YAML::Value << "furrow-dataset";
  y << YAML::Key << "version" << YAML::Value << 1;
  y << YAML::Key << "name" << YAML::Value << info.name;
  y << YAML::Key << "generator" << YAML::Value << info.generator;
  y << YAML::Key << "scenario" << YAML::Value << info.scenario;
  y << YAML::Key << "seed" << YAML::Value << info.seed;
  if (!info.source.empty()) y << YAML::Key << "source" << YAML::Value << info.source;
  y << YAML::Key << "frames" << YAML::Value
    << (info.frames.empty()
            ? std::string("body: x forward, y left, z up, origin at the axle centre on the ground; "
                          "world: field plane, origin at the field corner (station)")
            : info.frames);
  y << YAML::Key << "streams" << YAML::Value << YAML::BeginSeq;
  for (const auto& s : info.streams) {
    y << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "name" << YAML::Value << s.name;
    y << YAML::Key << "kind" << YAML::Value << s.kind;
    y << YAML::Key << "rate_hz" << YAML::Value << std::round(s.rate_hz * 1000.0) / 1000.0;
    y << YAML::Key << "count" << YAML::Value << s.count;
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
  if (!info.cameras.empty()) {
    y << YAML::Key << "cameras" << YAML::Value << YAML::BeginMap;
    for (const auto& [name, m] : info.cameras) {
      y << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap;
      y << YAML::Key << "position_body" << YAML::Value << YAML::Flow << YAML::BeginSeq << m.x << m.y
        << m.z << YAML::EndSeq;
      y << YAML::Key << "pitch_down_rad" << YAML::Value << m.pitch_down_rad;
      y << YAML::Key << "yaw_rad" << YAML::Value << m.yaw_rad;
      y << YAML::Key << "calibration" << YAML::Value << ("calib/" + name + ".yaml");
      y << YAML::EndMap;
    }
    y << YAML::EndMap;
  }
  if (info.station) {
    const StationInfo& s = *info.station;
    y << YAML::Key << "station" << YAML::Value << YAML::Flow << YAML::BeginMap;
    y << YAML::Key << "x" << YAML::Value << s.x << YAML::Key << "y" << YAML::Value << s.y;
    y << YAML::Key << "theta" << YAML::Value << s.theta;
    y << YAML::Key << "mount_height_m" << YAML::Value << s.mount_height_m;
    y << YAML::Key << "baseline_m" << YAML::Value << s.baseline_m;
    y << YAML::Key << "calibration" << YAML::Value << "calib/stereo.yaml";
    y << YAML::EndMap;
  }
  y << YAML::EndMap;
  {
    std::ofstream f(tmp_ / "dataset.yaml");
    f << y.c_str() << "\n";
    f.flush();
    if (!f) {
      abort();
      return Status::error("cannot write '" + (tmp_ / "dataset.yaml").string() + "'");
    }
  }
  return Status::ok();
}

void DatasetWriter::abort() {
  streams_.clear();
  std::error_code ec;
  if (!tmp_.empty()) fs::remove_all(tmp_, ec);
  open_ = false;
}

// ------------------------------------------------------------------------------------------------
// Image stream reader

// Decodes images in submission order on one thread. Destroying it abandons the queued work (their
// futures report broken_promise, which nobody waits for any more) and joins the thread.
class ImageStreamReader::Decoder {
 public:
  explicit Decoder(const std::string& folder) : thread_([this, folder] {
    // Named for top -H / perf: "rd:" and the stream folder (15 characters at most).
    const std::string name = ("rd:" + folder).substr(0, 15);
    pthread_setname_np(pthread_self(), name.c_str());
    loop();
  }) {}
  ~Decoder() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    wake_.notify_one();
    thread_.join();
  }
  std::shared_future<Decoded> submit(std::function<Decoded()> work) {
    std::packaged_task<Decoded()> task(std::move(work));
    std::shared_future<Decoded> f = task.get_future().share();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      queue_.push_back(std::move(task));
    }
    wake_.notify_one();
    return f;
  }

 private:
  void loop() {
    for (;;) {
      std::packaged_task<Decoded()> task;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        wake_.wait(lock, [this] { return stop_ || !queue_.empty(); });
        if (stop_) return;
        task = std::move(queue_.front());
        queue_.pop_front();
      }
      task();
    }
  }
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::packaged_task<Decoded()>> queue_;
  bool stop_ = false;
  std::thread thread_;  // last: starts after the members it uses exist
};

ImageStreamReader::ImageStreamReader() = default;
ImageStreamReader::~ImageStreamReader() = default;
ImageStreamReader::ImageStreamReader(ImageStreamReader&&) noexcept = default;
ImageStreamReader& ImageStreamReader::operator=(ImageStreamReader&&) noexcept = default;

Status ImageStreamReader::open(const fs::path& dir, const std::string& folder, Options options) {
  dir_ = dir / folder;
  folder_ = folder;
  options_ = options;
  stamps_path_ = dir_ / "timestamps.csv";
  file_.open(stamps_path_);
  if (!file_) return Status::error("cannot open '" + stamps_path_.string() + "'");
  // Count rows (not stored) and PNG files (directory entries only).
  std::int64_t rows = 0;
  {
    std::ifstream count(stamps_path_);
    std::string line;
    bool first = true;
    while (std::getline(count, line)) {
      if (first) {
        first = false;
        if (line.rfind("index", 0) == 0) continue;
      }
      if (!blank_or_comment(line)) ++rows;
    }
  }
  std::int64_t pngs = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir_, ec)) {
    if (e.path().extension() == ".png") ++pngs;
  }
  if (pngs > rows) {
    return Status::error("'" + stamps_path_.string() + "' has " + std::to_string(rows) +
                         " rows but '" + dir_.string() + "' holds " + std::to_string(pngs) +
                         " images: the timestamp file is shorter than the image list");
  }
  rows_ = rows;
  line_no_ = 0;
  have_row_ = at_end_ = false;
  last_stamp_.reset();
  skipped_ = 0;
  ahead_.clear();
  source_ = Source{dir_, folder_, stamps_path_.filename().string()};
  decoder_.reset();
  if (options_.prefetch > 0) decoder_ = std::make_unique<Decoder>(folder_);
  return Status::ok();
}

Status ImageStreamReader::read_row() {
  std::string line;
  while (std::getline(file_, line)) {
    ++line_no_;
    if (line_no_ == 1 && line.rfind("index", 0) == 0) continue;
    if (blank_or_comment(line)) continue;
    const auto f = split(line, ',');
    const std::string where = stamps_path_.string() + ":" + std::to_string(line_no_);
    if (f.size() != 2 || !parse_int64(f[0], row_index_) || !parse_int64(f[1], row_stamp_)) {
      return Status::error(where + ": expected 'index,stamp_ns', got '" + excerpt(line) + "'");
    }
    if (last_stamp_ && row_stamp_ <= *last_stamp_) {
      return Status::error(where + ": frame " + std::to_string(row_index_) + " stamp " +
                           std::to_string(row_stamp_) + " ns is not after the previous " +
                           std::to_string(*last_stamp_) + " ns (stamps must increase)");
    }
    last_stamp_ = row_stamp_;
    have_row_ = true;
    return Status::ok();
  }
  at_end_ = true;
  return Status::ok();
}

ImageStreamReader::Decoded ImageStreamReader::decode(const Source& src, const Pending& row) {
  Decoded d;
  const fs::path p = src.dir / image_name(row.index);
  // One PngReader per thread: it keeps its buffers and inflater between frames.
  thread_local PngReader png;
  d.image = png.read(p);
  if (!d.image.empty()) return d;
  // Only now find out why (the common case costs no extra stat).
  const std::string what = "frame " + std::to_string(row.index) + " of '" + src.folder + "'";
  std::error_code ec;
  if (!fs::exists(p, ec)) {
    d.problem = "missing image '" + p.string() + "' (" + what + ", listed in " + src.stamps_name +
                " line " + std::to_string(row.line_no) + ")";
  } else {
    d.problem = "corrupt or unreadable image '" + p.string() + "' (" + what + "): " + png.error();
  }
  return d;
}

// Reads rows (in order, on this thread) until `prefetch` frames are pending, handing each image
// to the decoder. Stops at the end or at a bad row, which next() reports when it gets there.
void ImageStreamReader::fill() {
  const std::size_t depth = static_cast<std::size_t>(std::max(options_.prefetch, 1));
  while (ahead_.size() < depth && !at_end_ && row_status_.is_ok()) {
    row_status_ = read_row();
    if (!row_status_.is_ok() || at_end_) break;
    have_row_ = false;
    Pending row;
    row.index = row_index_;
    row.stamp = row_stamp_;
    row.line_no = line_no_;
    if (decoder_) {
      // By value: the task must not depend on this reader (it may be moved meanwhile).
      row.decoded = decoder_->submit([src = source_, row] { return decode(src, row); });
    }
    ahead_.push_back(std::move(row));
  }
}

std::optional<std::int64_t> ImageStreamReader::peek_stamp() {
  fill();
  if (!ahead_.empty()) return ahead_.front().stamp;
  if (!row_status_.is_ok()) return std::int64_t{0};  // surface the error at the next next()
  return std::nullopt;
}

Status ImageStreamReader::next(std::int64_t& stamp, std::int64_t& index, cv::Mat& image) {
  for (;;) {
    fill();
    if (ahead_.empty()) {
      if (!row_status_.is_ok()) return row_status_;
      return Status::end_of_stream();
    }
    const Pending row = std::move(ahead_.front());
    ahead_.pop_front();
    Decoded d = row.decoded.valid() ? row.decoded.get() : decode(source_, row);
    if (!d.problem.empty()) {
      if (options_.skip_corrupt) {
        ++skipped_;
        continue;
      }
      return Status::error(d.problem);
    }
    fill();  // keep the decoder busy while the caller works on this frame
    stamp = row.stamp;
    index = row.index;
    image = std::move(d.image);
    return Status::ok();
  }
}

// ------------------------------------------------------------------------------------------------
// Record stream reader

Status RecordStreamReader::open(const fs::path& file, Kind kind) {
  path_ = file;
  kind_ = kind;
  file_.open(file);
  if (!file_) return Status::error("cannot open '" + file.string() + "'");
  return Status::ok();
}

Status RecordStreamReader::read_row() {
  std::string line;
  while (std::getline(file_, line)) {
    ++line_no_;
    if (blank_or_comment(line)) continue;
    if (line_no_ == 1 && line.rfind("stamp_ns", 0) == 0) continue;
    const std::string where = path_.string() + ":" + std::to_string(line_no_);
    const auto f = kind_ == Kind::kGroundtruth ? split_ws(line) : split(line, ',');
    const std::size_t want = kind_ == Kind::kGroundtruth ? 8 : kind_ == Kind::kServo ? 3 : 7;
    if (f.size() != want) {
      return Status::error(where + ": expected " + std::to_string(want) + " fields, got " +
                           std::to_string(f.size()));
    }
    if (kind_ == Kind::kGroundtruth) {
      auto t = parse_tum_time(f[0]);
      if (!t) return Status::error(where + ": bad time '" + excerpt(f[0]) + "'");
      stamp_ = *t;
    } else if (!parse_int64(f[0], stamp_)) {
      return Status::error(where + ": bad stamp_ns '" + excerpt(f[0]) + "'");
    }
    values_.assign(want - 1, 0.0);
    for (std::size_t i = 1; i < want; ++i) {
      if (!parse_double(f[i], values_[i - 1])) {
        return Status::error(where + ": field " + std::to_string(i + 1) + " '" + excerpt(f[i]) +
                             "' is not a finite number");
      }
    }
    if (kind_ == Kind::kGroundtruth) {
      // A rotation is a unit quaternion: (0, 0, 0, 0) or a scaled one is a broken file, not a
      // heading of 0 (same tolerance as furrow eval's TUM reader).
      const double norm = std::sqrt(values_[3] * values_[3] + values_[4] * values_[4] +
                                    values_[5] * values_[5] + values_[6] * values_[6]);
      if (!(std::fabs(norm - 1.0) <= 0.01)) {
        return Status::error(where + ": quaternion (qx qy qz qw) = (" + f[4] + " " + f[5] + " " +
                             f[6] + " " + f[7] + ") has norm " + num(norm) +
                             ", not 1 (TUM order is t x y z qx qy qz qw, scalar last)");
      }
    }
    if (last_stamp_ && stamp_ <= *last_stamp_) {
      return Status::error(where + ": stamp " + std::to_string(stamp_) +
                           " ns is not after the previous " + std::to_string(*last_stamp_) +
                           " ns (stamps must increase)");
    }
    last_stamp_ = stamp_;
    have_row_ = true;
    return Status::ok();
  }
  at_end_ = true;
  return Status::ok();
}

std::optional<std::int64_t> RecordStreamReader::peek_stamp() {
  if (!have_row_ && !at_end_ && row_status_.is_ok()) row_status_ = read_row();
  if (!row_status_.is_ok()) return std::int64_t{0};
  if (at_end_) return std::nullopt;
  return stamp_;
}

Status RecordStreamReader::next(std::int64_t& stamp, msg::Pose2D* pose, msg::ServoCommand* servo,
                                msg::ActuatorCommand* cmd) {
  if (!have_row_ && !at_end_ && row_status_.is_ok()) row_status_ = read_row();
  if (!row_status_.is_ok()) return row_status_;
  if (at_end_) return Status::end_of_stream();
  have_row_ = false;
  stamp = stamp_;
  const auto& v = values_;
  if (kind_ == Kind::kGroundtruth && pose) {
    pose->x = v[0];
    pose->y = v[1];
    pose->theta = 2.0 * std::atan2(v[5], v[6]);
    // A general TUM file may carry a full quaternion: take its yaw.
    if (v[3] != 0.0 || v[4] != 0.0) {
      const double qx = v[3], qy = v[4], qz = v[5], qw = v[6];
      pose->theta = std::atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz));
    }
    if (pose->theta > M_PI) pose->theta -= 2.0 * M_PI;
    if (pose->theta <= -M_PI) pose->theta += 2.0 * M_PI;
  } else if (kind_ == Kind::kServo && servo) {
    servo->pan_angle = v[0];
    servo->applied_pan_angle = v[1];
  } else if (kind_ == Kind::kActuators && cmd) {
    cmd->left_clutch = v[0];
    cmd->right_clutch = v[1];
    cmd->main_clutch = v[2];
    cmd->brake = v[3];
    cmd->throttle = v[4];
    cmd->gear = static_cast<int>(std::lround(v[5]));
  }
  return Status::ok();
}

}  // namespace furrow::io
