// SPDX-License-Identifier: Apache-2.0
#include "import_cli.hpp"

#include "furrow/cli_parse.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "io/dataset.hpp"
#include "io/import/calibration.hpp"
#include "io/import/groundtruth.hpp"
#include "io/import/image_source.hpp"
#include "io/import/text_table.hpp"
#include "io/import/time_offset.hpp"
#include "vo/opencv_baseline.hpp"

namespace furrow::importer {

namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

constexpr const char* kUsage = R"(usage: furrow import [SPEC.yaml] --out DIR [options]

Turns an outside recording into a Furrow dataset (docs/dataset.md "Importing a recording"):
down/*.png + timestamps.csv, groundtruth.tum (the vehicle body's planar pose), calib/down.yaml
and dataset.yaml with the camera's mounting, so that the VO graphs replay it with the right
geometry and `furrow eval` compares against the right frame. Every option below can also be a key
of an import spec YAML (same name without the dashes; paths relative to the spec's folder);
options given here override the spec.

Frames (one of):
  --images DIR            image folder, sorted numerically (test2.png before test10.png)
  --pattern GLOB          only the files of DIR matching GLOB (default: png jpg jpeg bmp tif pgm ppm)
  --image-list FILE       one image path per line (relative to FILE's folder)
  --video FILE            a video file (OpenCV / FFmpeg)
  --euroc DIR             an EuRoC / ASL folder (DIR/mav0/cam0/data.csv, sensor.yaml, and the
                          ground truth of state_groundtruth_estimate0 or leica0)
  --euroc-camera NAME     camera folder of --euroc (default cam0)
  --tum-rgbd DIR          a TUM RGB-D sequence (DIR/rgb.txt, DIR/groundtruth.txt)
  --grey                  store the frames as 8-bit grey (default: as they are, grey or colour)

Stamps (images and videos; EuRoC and TUM RGB-D carry their own):
  --stamps FILE           a table of stamps: --stamps-time-column (default 0) and, to match rows to
                          images, --stamps-image-column (file name or frame number); without it
                          row i is frame i
  --stamps-unit U         s | ms | us | ns (default s), for --stamps and --stamps-from-names
  --stamps-from-names     the number in each file name is its stamp (1403636579763555584.png)
  --fps F [--start S]     frame i at S + i / F
  (a video without --fps uses the container's frame times)
  --gt-frame-column COL   the ground-truth log records the index of the frame being taken: a
                          frame's time is the first row logging its index, minus --latency;
                          indices never logged are interpolated
  --latency S             exposure before that row, seconds (default 0)
  --frame-index names|order  a frame's index is the number in its file name (default) or its
                          position from --first-index (default 0)

Ground truth:
  --gt FILE               ground truth; --gt-format tum | csv | euroc (default tum; csv when
                          --gt-columns or --gt-frame-column is given)
  --gt-columns LIST       csv columns, ROLE=COLUMN by header name or 0-based number:
                          t, x, y, z and qx, qy, qz [, qw] or yaw (e.g. t=time_s,x=x_m,y=y_m,
                          qx=qx,qy=qy,qz=qz: without qw, qw = sqrt(1 - qx^2 - qy^2 - qz^2))
  --gt-time-unit U        s | ms | us | ns (default s; euroc ns)
  --gt-yaw-unit rad|deg   for a yaw column (default rad)
  --gt-pose camera|body   what the ground truth tracks (default camera)
  --gt-forward AXIS       axis of the tracked frame along the vehicle's forward, i.e. the image
                          top of a downward camera: +x -x +y -y +z -z (default +x)
  --gt-orientation tracked-in-world|world-in-tracked  the quaternion is the tracked frame's
                          orientation in the world (default), or its inverse (it rotates world
                          coordinates into the tracked frame, as some motion-capture exports do)
  --gt-yaw-offset DEG     added to the ground-truth heading (default 0)
  --gt-heading orientation|travel  heading from the orientation (default) or, for ground truth
                          without one (EuRoC leica0), from the direction of travel
  --time-offset S         ground-truth time = image time + S (default 0)
  --estimate-offset       estimate that offset: the heading of a quick VO pass over the frames
                          (OpenCV, as vo.opencv_baseline) is aligned with the ground truth's by
                          its 1 s increments; --max-offset S bounds the search (default 0.5)
  --offset-from FILE.tum  estimate it from this trajectory (on the image clock) instead
  --gt-hold-start S       ground truth that starts at most S after the first frame is held back
                          to it, so that the VO graphs start at its first pose (default 0.25)

Camera:
  --calib FILE            intrinsics: OpenCV FileStorage YAML, ROS camera_info YAML, Kalibr
                          camchain (--calib-camera cam0) or EuRoC sensor.yaml
  --focal F | --fx F --fy F  focal length(s) in pixels at the image size
  --cx U --cy V           principal point (default: the image centre, (w - 1) / 2, (h - 1) / 2)
  --distortion LIST       k1,k2,p1,p2[,k3] (default none)
  --height H              camera above the ground, m; `gt-median`: the median ground-truth
                          camera height minus --floor-z (default 0)
  --ahead A --lateral L   camera position ahead of / left of the axle centre, m (default 0)
  --yaw DEG               camera yaw on the body: 0 = image top forward (default 0)
  --pitch-down DEG        optical axis below the horizontal (default 90: straight down)
  Without --height the dataset has no camera mounting; the VO graphs then ask for it.

Output:
  --out DIR               dataset folder to create (required)
  --force                 replace DIR if it exists
  --name NAME             dataset name (default: DIR's name)
  --quiet                 no progress

Examples:
  # the development recording of docs/dataset.md, from its spec:
  furrow import experiments/real_opticflow_direct_dev/import.yaml --out out/datasets/real_dev
  # an image folder at 30 fps with a TUM trajectory of the vehicle:
  furrow import --images rec/img --fps 30 --gt rec/gt.tum --gt-pose body --focal 600 \
      --height 0.6 --ahead 0.75 --out data/rec
  # EuRoC, TUM RGB-D:
  furrow import --euroc MH_01_easy --height 1.0 --out data/mh01
  furrow import --tum-rgbd rgbd_dataset_freiburg1_xyz --focal 517.3 --out data/fr1_xyz
Exit status: 0 done, 1 bad input (the message names the file and line), 2 bad usage.
)";

// ---- settings: command line and spec file ------------------------------------------------------

enum class Kind { kPath, kText, kNumber, kFlag };

const std::map<std::string, Kind>& known_keys() {
  static const std::map<std::string, Kind> k = {
      {"out", Kind::kPath},          {"force", Kind::kFlag},
      {"name", Kind::kText},         {"grey", Kind::kFlag},
      {"quiet", Kind::kFlag},        {"images", Kind::kPath},
      {"pattern", Kind::kText},      {"image-list", Kind::kPath},
      {"video", Kind::kPath},        {"euroc", Kind::kPath},
      {"euroc-camera", Kind::kText}, {"tum-rgbd", Kind::kPath},
      {"stamps", Kind::kPath},       {"stamps-time-column", Kind::kText},
      {"stamps-image-column", Kind::kText}, {"stamps-unit", Kind::kText},
      {"stamps-from-names", Kind::kFlag},   {"fps", Kind::kNumber},
      {"start", Kind::kNumber},      {"gt-frame-column", Kind::kText},
      {"latency", Kind::kNumber},    {"frame-index", Kind::kText},
      {"first-index", Kind::kNumber}, {"gt", Kind::kPath},
      {"gt-format", Kind::kText},    {"gt-columns", Kind::kText},
      {"gt-time-unit", Kind::kText}, {"gt-yaw-unit", Kind::kText},
      {"gt-pose", Kind::kText},      {"gt-forward", Kind::kText},
      {"gt-orientation", Kind::kText},
      {"gt-yaw-offset", Kind::kNumber}, {"gt-heading", Kind::kText},
      {"time-offset", Kind::kNumber}, {"estimate-offset", Kind::kFlag},
      {"gt-hold-start", Kind::kNumber},
      {"max-offset", Kind::kNumber}, {"offset-from", Kind::kPath},
      {"calib", Kind::kPath},        {"calib-camera", Kind::kText},
      {"focal", Kind::kNumber},      {"fx", Kind::kNumber},
      {"fy", Kind::kNumber},         {"cx", Kind::kNumber},
      {"cy", Kind::kNumber},         {"distortion", Kind::kText},
      {"height", Kind::kText},       {"floor-z", Kind::kNumber},
      {"ahead", Kind::kNumber},      {"lateral", Kind::kNumber},
      {"yaw", Kind::kNumber},        {"pitch-down", Kind::kNumber},
  };
  return k;
}

class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct Setting {
  std::string value;
  std::string origin;  // "--height" or "spec.yaml:12"
  fs::path base;       // relative paths are from here
};

class Settings {
 public:
  void set(const std::string& key, Setting s) { map_[key] = std::move(s); }
  bool has(const std::string& k) const { return map_.count(k) > 0; }
  std::string text(const std::string& k, const std::string& def = "") const {
    const auto it = map_.find(k);
    return it == map_.end() ? def : it->second.value;
  }
  bool flag(const std::string& k) const {
    const auto it = map_.find(k);
    if (it == map_.end()) return false;
    const std::string v = lower(it->second.value);
    if (v == "" || v == "true" || v == "yes" || v == "1") return true;
    if (v == "false" || v == "no" || v == "0") return false;
    throw ImportError(it->second.origin + ": '" + k + "' is a switch (true or false), got '" +
                      it->second.value + "'");
  }
  double number(const std::string& k, double def) const {
    const auto it = map_.find(k);
    if (it == map_.end()) return def;
    double v = 0;
    if (!parse_double(it->second.value, v)) {
      throw ImportError(it->second.origin + ": '" + k + "' must be a number, got '" +
                        it->second.value + "'");
    }
    return v;
  }
  double positive(const std::string& k, double def) const {
    const double v = number(k, def);
    if (has(k) && !(v > 0)) throw ImportError(origin(k) + ": '" + k + "' must be > 0");
    return v;
  }
  fs::path path(const std::string& k) const {
    const auto it = map_.find(k);
    if (it == map_.end()) return {};
    fs::path p(it->second.value);
    if (p.is_relative() && !it->second.base.empty()) p = (it->second.base / p).lexically_normal();
    return p;
  }
  std::string origin(const std::string& k) const {
    const auto it = map_.find(k);
    return it == map_.end() ? k : it->second.origin;
  }
  // The choice `k` among `choices` (or `def`); an error names where it was set.
  std::string choice(const std::string& k, const std::string& def,
                     std::initializer_list<const char*> choices) const {
    const std::string v = text(k, def);
    std::string list;
    for (const char* c : choices) {
      if (v == c) return v;
      list += (list.empty() ? "" : ", ") + std::string(c);
    }
    throw ImportError(origin(k) + ": '" + k + "' must be one of " + list + ", got '" + v + "'");
  }

 private:
  std::map<std::string, Setting> map_;
};

void read_spec(const fs::path& file, Settings& s) {
  YAML::Node y;
  try {
    y = YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw UsageError("cannot open import spec '" + file.string() + "'");
  } catch (const YAML::Exception& e) {
    throw ImportError(file.string() + ":" + std::to_string(e.mark.line + 1) + ": " + e.msg);
  }
  if (!y.IsMap()) throw ImportError(file.string() + ": an import spec is a mapping of option: value");
  for (const auto& kv : y) {
    const std::string key = kv.first.Scalar();
    const std::string where = file.string() + ":" + std::to_string(kv.first.Mark().line + 1);
    if (!known_keys().count(key)) {
      throw ImportError(where + ": unknown key '" + key + "' (the keys are the options of "
                                                          "`furrow import --help` without --)");
    }
    std::string value;
    if (kv.second.IsSequence()) {
      for (const auto& e : kv.second) value += (value.empty() ? "" : ",") + e.Scalar();
    } else if (kv.second.IsMap()) {
      // gt-columns: {t: time_s, x: x_m}
      for (const auto& c : kv.second) {
        value += (value.empty() ? "" : ",") + c.first.Scalar() + "=" + c.second.Scalar();
      }
    } else {
      value = kv.second.Scalar();
    }
    s.set(key, Setting{value, where, fs::absolute(file).parent_path()});
  }
}

// ---- what gets imported ------------------------------------------------------------------------

struct Frame {
  fs::path file;       // image file ("" for video frames)
  std::string name;    // for messages
  std::int64_t stamp = 0;
  long long index = 0;  // frame index (file-name number or position)
};

struct Plan {
  std::vector<Frame> frames;
  bool video = false;
  fs::path video_file;
  std::vector<BodyPose> gt;  // on the image clock
  std::size_t gt_rows = 0;
  std::vector<GtSample> gt_samples;
  std::optional<io::CameraCalibration> calib;
  std::optional<ImportedCalibration> imported_calib;
  std::vector<std::string> notes;
  std::string source;  // one line: what was imported
};

long long frame_number(const Frame& f, const std::string& mode, long long first, std::size_t pos) {
  if (mode == "order") return first + static_cast<long long>(pos);
  const auto n = number_in_name(f.name);
  long long k = 0;
  if (!n || !parse_int64(*n, k)) {
    throw ImportError(f.file.string() + ": no frame number in the file name (use --frame-index "
                                        "order to number frames by position)");
  }
  return k;
}

void check_increasing(const std::vector<Frame>& frames) {
  for (std::size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].stamp <= frames[i - 1].stamp) {
      throw ImportError("frame '" + frames[i].name + "' is stamped " +
                        io::format_tum_time(frames[i].stamp) + " s, not after '" +
                        frames[i - 1].name + "' (" + io::format_tum_time(frames[i - 1].stamp) +
                        " s): stamps must increase in frame order");
    }
  }
}

// EuRoC: mav0/<cam>/data.csv `#timestamp [ns],filename`.
void euroc_frames(const fs::path& root, const std::string& cam, Plan& plan, Settings& s) {
  fs::path mav = root / "mav0";
  std::error_code ec;
  if (!fs::is_directory(mav, ec)) {
    if (root.filename() == "mav0") {
      mav = root;
    } else {
      throw ImportError(root.string() + ": not an EuRoC/ASL folder (no mav0/)");
    }
  }
  const fs::path csv = mav / cam / "data.csv";
  const TextTable t = read_table(csv, "auto");
  if (t.rows.front().size() < 2) {
    throw ImportError(t.where(0) + ": expected `timestamp [ns],filename`");
  }
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    Frame f;
    bool ok = false;
    f.stamp = to_ns(t.rows[r][0], "ns", &ok);
    if (!ok) throw ImportError(t.where(r) + ": timestamp '" + t.rows[r][0] + "' is not a number");
    f.name = t.rows[r][1];
    f.file = mav / cam / "data" / f.name;
    if (!fs::is_regular_file(f.file, ec)) {
      throw ImportError(t.where(r) + ": image " + f.file.string() + " not found");
    }
    f.index = static_cast<long long>(r);
    plan.frames.push_back(f);
  }
  const fs::path sensor = mav / cam / "sensor.yaml";
  if (!s.has("calib") && fs::exists(sensor, ec)) {
    s.set("calib", Setting{sensor.string(), "--euroc", {}});
  }
  if (!s.has("gt")) {
    const fs::path a = mav / "state_groundtruth_estimate0" / "data.csv";
    const fs::path b = mav / "leica0" / "data.csv";
    if (fs::exists(a, ec)) {
      s.set("gt", Setting{a.string(), "--euroc", {}});
    } else if (fs::exists(b, ec)) {
      s.set("gt", Setting{b.string(), "--euroc", {}});
      if (!s.has("gt-heading")) {
        s.set("gt-heading", Setting{"travel", "--euroc", {}});
        plan.notes.push_back("EuRoC leica0 has positions only: the heading is the direction of "
                             "travel (--gt-heading travel)");
      }
    }
    if (s.has("gt")) {
      if (!s.has("gt-format")) s.set("gt-format", Setting{"euroc", "--euroc", {}});
      // The EuRoC ground truth is the body (IMU) frame, x forward.
      if (!s.has("gt-pose")) s.set("gt-pose", Setting{"body", "--euroc", {}});
    }
  }
  plan.source = "EuRoC " + (mav / cam).string();
}

// TUM RGB-D: rgb.txt `timestamp filename`, groundtruth.txt `timestamp tx ty tz qx qy qz qw`.
void tum_rgbd_frames(const fs::path& root, Plan& plan, Settings& s) {
  const TextTable t = read_table(root / "rgb.txt", "no");
  if (t.rows.front().size() < 2) throw ImportError(t.where(0) + ": expected `timestamp filename`");
  std::error_code ec;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    Frame f;
    bool ok = false;
    f.stamp = to_ns(t.rows[r][0], "s", &ok);
    if (!ok) throw ImportError(t.where(r) + ": timestamp '" + t.rows[r][0] + "' is not a number");
    f.name = t.rows[r][1];
    f.file = root / f.name;
    if (!fs::is_regular_file(f.file, ec)) {
      throw ImportError(t.where(r) + ": image " + f.file.string() + " not found");
    }
    f.index = static_cast<long long>(r);
    plan.frames.push_back(f);
  }
  if (!s.has("gt") && fs::exists(root / "groundtruth.txt", ec)) {
    s.set("gt", Setting{(root / "groundtruth.txt").string(), "--tum-rgbd", {}});
    if (!s.has("gt-format")) s.set("gt-format", Setting{"tum", "--tum-rgbd", {}});
    // TUM RGB-D's ground truth is the colour camera's optical centre, optical frame (z along the
    // view): forward is +z for a camera looking ahead.
    if (!s.has("gt-pose")) s.set("gt-pose", Setting{"camera", "--tum-rgbd", {}});
    if (!s.has("gt-forward")) s.set("gt-forward", Setting{"+z", "--tum-rgbd", {}});
  }
  plan.source = "TUM RGB-D " + root.string();
}

// Stamps from a table, by image column or by order.
void stamps_from_table(const Settings& s, Plan& plan) {
  const fs::path file = s.path("stamps");
  const TextTable t = read_table(file, "auto");
  const std::size_t ct = t.column(s.text("stamps-time-column", "0"), "stamps");
  const std::string unit = s.choice("stamps-unit", "s", {"s", "ms", "us", "ns"});
  auto stamp_of = [&](std::size_t r) {
    bool ok = false;
    const long long v = to_ns(t.rows[r][ct], unit, &ok);
    if (!ok) throw ImportError(t.where(r) + ": stamp '" + t.rows[r][ct] + "' is not a number");
    return static_cast<std::int64_t>(v);
  };
  if (s.has("stamps-image-column")) {
    const std::size_t ci = t.column(s.text("stamps-image-column"), "the image");
    std::map<std::string, std::int64_t> by_name;
    std::map<long long, std::int64_t> by_index;
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const std::string key = t.rows[r][ci];
      by_name[fs::path(key).filename().string()] = stamp_of(r);
      long long k = 0;
      if (parse_int64(key, k)) by_index[k] = stamp_of(r);
    }
    for (Frame& f : plan.frames) {
      auto it = by_name.find(f.name);
      if (it != by_name.end()) {
        f.stamp = it->second;
        continue;
      }
      auto jt = by_index.find(f.index);
      if (jt != by_index.end()) {
        f.stamp = jt->second;
        continue;
      }
      throw ImportError(file.string() + ": no row for image '" + f.name + "' (frame " +
                        std::to_string(f.index) + ") in column " + s.text("stamps-image-column"));
    }
    return;
  }
  if (t.rows.size() != plan.frames.size()) {
    throw ImportError(file.string() + ": " + std::to_string(t.rows.size()) + " stamps for " +
                      std::to_string(plan.frames.size()) +
                      " frames (row i is frame i; give --stamps-image-column to match by name)");
  }
  for (std::size_t i = 0; i < plan.frames.size(); ++i) plan.frames[i].stamp = stamp_of(i);
}

void assign_stamps(const Settings& s, Plan& plan, const TextTable* gt_log) {
  const std::string mode = s.choice("frame-index", "names", {"names", "order"});
  const auto first = static_cast<long long>(s.number("first-index", 0));
  for (std::size_t i = 0; i < plan.frames.size(); ++i) {
    if (plan.video) {
      plan.frames[i].index = first + static_cast<long long>(i);
    } else if (s.has("gt-frame-column") || mode == "order") {
      // Only the frame log needs the numbers from the names; matching stamps by number uses
      // them when they are there.
      plan.frames[i].index = frame_number(plan.frames[i], mode, first, i);
    } else if (const auto n = number_in_name(plan.frames[i].name)) {
      long long k = 0;
      if (parse_int64(*n, k)) plan.frames[i].index = k;
    }
  }
  int ways = 0;
  for (const char* k : {"stamps", "stamps-from-names", "fps", "gt-frame-column"}) {
    if (s.has(k) && (std::string(k) != "stamps-from-names" || s.flag(k))) ++ways;
  }
  if (ways > 1) {
    throw UsageError("give one of --stamps, --stamps-from-names, --fps, --gt-frame-column");
  }
  if (s.has("stamps")) {
    stamps_from_table(s, plan);
  } else if (s.flag("stamps-from-names")) {
    const std::string unit = s.choice("stamps-unit", "s", {"s", "ms", "us", "ns"});
    for (Frame& f : plan.frames) {
      const auto n = number_in_name(f.name);
      bool ok = false;
      if (n) f.stamp = to_ns(*n, unit, &ok);
      if (!ok) throw ImportError(f.file.string() + ": no stamp in the file name");
    }
  } else if (s.has("fps")) {
    const double fps = s.positive("fps", 0);
    const double start = s.number("start", 0);
    for (std::size_t i = 0; i < plan.frames.size(); ++i) {
      plan.frames[i].stamp = static_cast<std::int64_t>(
          std::llround((start + static_cast<double>(i) / fps) * 1e9));
    }
  } else if (s.has("gt-frame-column")) {
    if (!gt_log) throw UsageError("--gt-frame-column needs --gt (the log that records the frames)");
    std::vector<long long> wanted;
    for (const Frame& f : plan.frames) wanted.push_back(f.index);
    std::size_t interpolated = 0;
    const std::string tcol = [&] {
      GtColumns c = parse_columns(s.text("gt-columns"));
      return c.t.empty() ? std::string("0") : c.t;
    }();
    const auto stamps = stamps_from_frame_log(
        *gt_log, tcol, s.text("gt-frame-column"), s.choice("gt-time-unit", "s", {"s", "ms", "us", "ns"}),
        s.number("latency", 0.0), wanted, &interpolated);
    for (Frame& f : plan.frames) f.stamp = stamps.at(f.index);
    if (interpolated > 0) {
      plan.notes.push_back(std::to_string(interpolated) + " of " +
                           std::to_string(plan.frames.size()) +
                           " frame indices are never logged in " + gt_log->file.string() +
                           ": their stamps are interpolated");
    }
  } else if (plan.frames.empty() || plan.frames.front().stamp == 0) {
    if (!plan.video) {
      throw UsageError("the frames need stamps: --stamps FILE, --stamps-from-names, --fps F or "
                       "--gt-frame-column COL");
    }
  }
}

// Quick VO pass: the heading the images show, accumulated OpenCV similarity rotations.
HeadingTrack image_heading(const Plan& plan, bool quiet, std::ostream& err) {
  vo::OpenCvBaseline vo;
  HeadingTrack h;
  double theta = 0.0;
  std::size_t fits = 0;
  auto add = [&](const cv::Mat& img, std::int64_t t) {
    const vo::SimilarityMotion m = vo.process(img);
    if (m.valid) {
      theta += m.angle;
      ++fits;
    }
    h.t_ns.push_back(t);
    h.theta.push_back(theta);
  };
  if (plan.video) {
    VideoSource v(plan.video_file);
    cv::Mat img;
    std::optional<std::int64_t> pos;
    for (std::size_t i = 0; i < plan.frames.size() && v.next(img, pos); ++i) {
      add(img, plan.frames[i].stamp);
    }
  } else {
    for (std::size_t i = 0; i < plan.frames.size(); ++i) {
      add(read_image(plan.frames[i].file, true), plan.frames[i].stamp);
      if (!quiet && i % 200 == 199) err << "furrow import: VO pass " << i + 1 << "/" << plan.frames.size() << "\r" << std::flush;
    }
  }
  if (!quiet) err << "furrow import: VO pass over " << plan.frames.size() << " frames, " << fits
                  << " fits           \n";
  return h;
}

HeadingTrack heading_of_trajectory(const fs::path& file) {
  const std::vector<GtSample> s = read_groundtruth(file, GtReadOptions{});
  HeadingTrack h;
  for (const GtSample& g : s) {
    h.t_ns.push_back(g.t_ns);
    h.theta.push_back(heading_of(*g.q, Eigen::Vector3d::UnitX(), g.where));
  }
  return h;
}

std::vector<double> parse_list(const std::string& text, const std::string& origin) {
  std::vector<double> v;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    double d = 0;
    if (!parse_double(trim(item), d)) {
      throw ImportError(origin + ": '" + item + "' is not a number");
    }
    v.push_back(d);
  }
  return v;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

int run(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  Settings s;
  std::vector<std::pair<std::string, std::string>> cli;  // applied after the spec
  fs::path spec;
  // The options are the spec file's keys (known_keys); the help is kUsage, which documents both.
  furrow::cli::App app("furrow import", "");
  app.formatter_fn([](const CLI::App*, std::string, CLI::AppFormatMode) { return std::string(kUsage); });
  app.add_option_function<std::string>("SPEC", [&spec](const std::string& f) { spec = f; }, "an import spec (YAML; the command line overrides it)");
  for (const auto& [key, kind] : known_keys()) {
    const std::string k = key;
    if (kind == Kind::kFlag) {
      app.add_flag_callback("--" + k, [&cli, k] { cli.emplace_back(k, ""); });
    } else {
      app.add_option_function<std::string>("--" + k,
                                           [&cli, k](const std::string& v) { cli.emplace_back(k, v); })
          ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    }
  }
  if (const auto done = furrow::cli::parse(app, args, out, err, " (one import spec at a time)")) {
    return *done;
  }
  if (!spec.empty()) read_spec(spec, s);
  for (const auto& [k, v] : cli) s.set(k, Setting{v, "--" + k, {}});
  if (!s.has("out")) throw UsageError("--out DIR is required (the dataset folder to create)");
  const bool quiet = s.flag("quiet");

  Plan plan;
  int sources = 0;
  for (const char* k : {"images", "image-list", "video", "euroc", "tum-rgbd"}) sources += s.has(k);
  if (sources != 1) {
    throw UsageError("give exactly one of --images, --image-list, --video, --euroc, --tum-rgbd");
  }
  if (s.has("images")) {
    for (const FrameRef& r : list_image_folder(s.path("images"), s.text("pattern"))) {
      plan.frames.push_back(Frame{r.file, r.name, 0, 0});
    }
    plan.source = "images " + s.path("images").string();
  } else if (s.has("image-list")) {
    for (const FrameRef& r : read_image_list(s.path("image-list"))) {
      plan.frames.push_back(Frame{r.file, r.name, 0, 0});
    }
    plan.source = "image list " + s.path("image-list").string();
  } else if (s.has("video")) {
    plan.video = true;
    plan.video_file = s.path("video");
    VideoSource v(plan.video_file);
    cv::Mat img;
    std::optional<std::int64_t> pos;
    // A first pass for the container's frame times: the writer needs them in order, and the
    // stamp options need the frame count.
    for (long long i = 0; v.next(img, pos); ++i) {
      Frame f;
      f.name = "frame " + std::to_string(i);
      f.index = i;
      f.stamp = pos.value_or(0);
      plan.frames.push_back(f);
    }
    if (plan.frames.empty()) throw ImportError(plan.video_file.string() + ": no frames decoded");
    if (!s.has("fps") && !s.has("stamps") && !s.has("gt-frame-column")) {
      bool have_times = plan.frames.size() < 2 || plan.frames.back().stamp > 0;
      if (!have_times) {
        if (!(v.fps() > 0)) {
          throw ImportError(plan.video_file.string() +
                            ": the container gives no frame times or rate; give --fps");
        }
        for (std::size_t i = 0; i < plan.frames.size(); ++i) {
          plan.frames[i].stamp = static_cast<std::int64_t>(std::llround(i * 1e9 / v.fps()));
        }
      }
    }
    plan.source = "video " + plan.video_file.string();
  } else if (s.has("euroc")) {
    euroc_frames(s.path("euroc"), s.text("euroc-camera", "cam0"), plan, s);
  } else {
    tum_rgbd_frames(s.path("tum-rgbd"), plan, s);
  }

  // Ground truth file (read early: a frame log gives the stamps).
  std::optional<TextTable> gt_log;
  GtReadOptions gro;
  if (s.has("gt")) {
    const std::string def_format =
        (s.has("gt-columns") || s.has("gt-frame-column")) ? "csv" : "tum";
    gro.format = s.choice("gt-format", def_format, {"tum", "csv", "euroc"});
    gro.columns = parse_columns(s.text("gt-columns"));
    gro.time_unit = s.choice("gt-time-unit", "s", {"s", "ms", "us", "ns"});
    gro.yaw_unit = s.choice("gt-yaw-unit", "rad", {"rad", "deg"});
    gro.inverse_rotation = s.choice("gt-orientation", "tracked-in-world",
                                    {"tracked-in-world", "world-in-tracked"}) == "world-in-tracked";
    if (s.has("gt-frame-column")) gt_log = read_table(s.path("gt"), "auto");
  } else {
    for (const char* k : {"gt-columns", "gt-frame-column", "gt-format", "estimate-offset",
                          "offset-from", "time-offset"}) {
      if (s.has(k)) throw UsageError("--" + std::string(k) + " needs --gt");
    }
  }
  assign_stamps(s, plan, gt_log ? &*gt_log : nullptr);
  check_increasing(plan.frames);

  // Intrinsics.
  cv::Size size;
  {
    cv::Mat first;
    if (plan.video) {
      VideoSource v(plan.video_file);
      std::optional<std::int64_t> pos;
      v.next(first, pos);
    } else {
      first = read_image(plan.frames.front().file, false);
    }
    size = first.size();
  }
  io::CameraCalibration calib;
  calib.width = size.width;
  calib.height = size.height;
  bool have_intrinsics = false;
  if (s.has("calib")) {
    plan.imported_calib = read_calibration(s.path("calib"), s.text("calib-camera", "cam0"));
    calib = plan.imported_calib->calib;
    have_intrinsics = true;
    if (calib.width != size.width || calib.height != size.height) {
      plan.notes.push_back("the calibration is for " + std::to_string(calib.width) + "x" +
                           std::to_string(calib.height) + ", the frames are " +
                           std::to_string(size.width) + "x" + std::to_string(size.height) +
                           ": Furrow scales it to the frame size");
    }
  }
  if (s.has("focal") || s.has("fx") || s.has("fy")) {
    if (have_intrinsics) throw UsageError("give --calib or --focal/--fx/--fy, not both");
    const double f = s.positive("focal", 0);
    const double fx = s.positive("fx", f), fy = s.positive("fy", s.has("fx") && !s.has("focal") ? fx : f);
    if (!(fx > 0) || !(fy > 0)) throw UsageError("--fx needs --fy (or give --focal)");
    calib.camera_matrix = cv::Matx33d(fx, 0, 0.5 * (size.width - 1), 0, fy,
                                      0.5 * (size.height - 1), 0, 0, 1);
    have_intrinsics = true;
  }
  if (s.has("cx") || s.has("cy")) {
    if (!have_intrinsics) throw UsageError("--cx/--cy need a focal length (--focal or --calib)");
    calib.camera_matrix(0, 2) = s.number("cx", calib.camera_matrix(0, 2));
    calib.camera_matrix(1, 2) = s.number("cy", calib.camera_matrix(1, 2));
  }
  if (s.has("distortion")) {
    std::vector<double> d = parse_list(s.text("distortion"), s.origin("distortion"));
    if (d.size() != 4 && d.size() != 5) {
      throw ImportError(s.origin("distortion") + ": give k1,k2,p1,p2 or k1,k2,p1,p2,k3");
    }
    d.resize(5, 0.0);
    calib.distortion = d;
  }
  if (!have_intrinsics) {
    throw UsageError("no camera intrinsics: give --calib FILE or --focal F (pixels at " +
                     std::to_string(size.width) + "x" + std::to_string(size.height) + ")");
  }

  // Mounting.
  io::CameraMounting mount;
  mount.x = s.number("ahead", 0.0);
  mount.y = s.number("lateral", 0.0);
  mount.yaw_rad = s.number("yaw", 0.0) * kDeg;
  mount.pitch_down_rad = s.number("pitch-down", 90.0) * kDeg;
  if (!(mount.pitch_down_rad > 0.0 && mount.pitch_down_rad <= kPi / 2 + 1e-9)) {
    throw ImportError(s.origin("pitch-down") + ": --pitch-down must be in (0, 90] degrees");
  }
  std::optional<double> height;

  // Ground truth -> body poses on the image clock.
  if (s.has("gt")) {
    plan.gt_samples = read_groundtruth(s.path("gt"), gro);
    plan.gt_rows = plan.gt_samples.size();
    BodyFrameOptions bo;
    bo.tracked_is_camera = s.choice("gt-pose", "camera", {"camera", "body"}) == "camera";
    bo.forward_axis = parse_axis(s.text("gt-forward", "+x"));
    bo.yaw_offset_rad = s.number("gt-yaw-offset", 0.0) * kDeg;
    bo.ahead = mount.x;
    bo.lateral = mount.y;
    bo.camera_yaw = mount.yaw_rad;
    bo.heading_from_travel =
        s.choice("gt-heading", "orientation", {"orientation", "travel"}) == "travel";
    std::vector<BodyPose> poses = to_body_poses(plan.gt_samples, bo);
    double offset = s.number("time-offset", 0.0);
    if (s.flag("estimate-offset") || s.has("offset-from")) {
      if (s.has("time-offset")) throw UsageError("--time-offset and an estimated offset exclude each other");
      const HeadingTrack track = s.has("offset-from") ? heading_of_trajectory(s.path("offset-from"))
                                                      : image_heading(plan, quiet, err);
      const OffsetEstimate e = estimate_time_offset(track, poses, s.positive("max-offset", 0.5));
      char buf[400];
      std::snprintf(buf, sizeof buf,
                    "time offset estimated: ground truth = image time %+.4f s (1 s heading-"
                    "increment RMS %.3f deg over %zu increments; %.3f deg without the offset)",
                    e.offset_s, e.rms_rad / kDeg, e.increments, e.rms_at_zero / kDeg);
      plan.notes.push_back(buf);
      if (e.opposite_sense) {
        std::snprintf(buf, sizeof buf,
                      "the images turn against the ground truth's heading (RMS %.2f deg turned "
                      "the other way, %.2f deg as given): the frame relation is wrong; check "
                      "--gt-orientation, --gt-forward and --gt-pose (docs/dataset.md)",
                      e.rms_opposite_rad / kDeg, e.rms_rad / kDeg);
        throw ImportError(buf);
      }
      offset = e.offset_s;
    }
    const auto off_ns = static_cast<std::int64_t>(std::llround(offset * 1e9));
    for (BodyPose& p : poses) p.t_ns -= off_ns;
    plan.gt = std::move(poses);
    if (s.text("height") == "gt-median") {
      if (!bo.tracked_is_camera) {
        throw ImportError(s.origin("height") + ": height gt-median needs --gt-pose camera");
      }
      std::vector<double> z;
      for (const GtSample& g : plan.gt_samples) z.push_back(g.p.z());
      height = median(z) - s.number("floor-z", 0.0);
    }
  }
  if (s.has("height") && !height) {
    if (s.text("height") == "gt-median") throw ImportError(s.origin("height") + ": gt-median needs --gt");
    height = s.positive("height", 0.0);
  }
  if (height && !(*height > 0.0)) {
    throw ImportError(s.origin("height") + ": the camera height comes out as " +
                      std::to_string(*height) + " m");
  }

  // Write.
  const fs::path out_dir = s.path("out");
  io::DatasetWriter w;
  if (Status st = w.open(out_dir, s.flag("force")); !st) throw ImportError(st.message());
  auto fail = [&](const Status& st) {
    if (!st) {
      w.abort();
      throw ImportError(st.message());
    }
  };
  const bool grey = s.flag("grey");
  if (plan.video) {
    VideoSource v(plan.video_file);
    cv::Mat img;
    std::optional<std::int64_t> pos;
    for (const Frame& f : plan.frames) {
      if (!v.next(img, pos)) {
        w.abort();
        throw ImportError(plan.video_file.string() + ": fewer frames on the second read");
      }
      if (grey && img.channels() == 3) cv::cvtColor(img, img, cv::COLOR_BGR2GRAY);
      fail(w.write_image(io::kDown, f.stamp, img));
    }
  } else {
    for (std::size_t i = 0; i < plan.frames.size(); ++i) {
      cv::Mat img;
      try {
        img = read_image(plan.frames[i].file, grey);
      } catch (...) {
        w.abort();
        throw;
      }
      if (img.size() != size) {
        w.abort();
        throw ImportError(plan.frames[i].file.string() + ": " + std::to_string(img.cols) + "x" +
                          std::to_string(img.rows) + ", the first frame is " +
                          std::to_string(size.width) + "x" + std::to_string(size.height));
      }
      fail(w.write_image(io::kDown, plan.frames[i].stamp, img));
      if (!quiet && i % 200 == 199) {
        err << "furrow import: " << i + 1 << "/" << plan.frames.size() << " frames\r" << std::flush;
      }
    }
  }
  std::size_t gt_written = 0;
  if (!plan.gt.empty()) {
    const std::int64_t t0 = plan.frames.front().stamp, t1 = plan.frames.back().stamp;
    std::vector<BodyPose> span;
    if (const auto a = interpolate(plan.gt, t0)) span.push_back(*a);
    for (const BodyPose& p : plan.gt) {
      if (p.t_ns > (span.empty() ? t0 - 1 : span.back().t_ns) && p.t_ns < t1) span.push_back(p);
    }
    if (const auto b = interpolate(plan.gt, t1); b && (span.empty() || b->t_ns > span.back().t_ns)) {
      span.push_back(*b);
    }
    if (span.size() < 2) {
      w.abort();
      throw ImportError(s.path("gt").string() + ": the ground truth (" +
                        io::format_tum_time(plan.gt.front().t_ns) + " .. " +
                        io::format_tum_time(plan.gt.back().t_ns) +
                        " s on the image clock) does not overlap the frames (" +
                        io::format_tum_time(t0) + " .. " + io::format_tum_time(t1) +
                        " s): a time offset (--time-offset, --estimate-offset) or the units?");
    }
    if (span.front().t_ns > t0) {
      // A graph starts its odometry at the first ground-truth pose only if it comes before the
      // first motion (vo.odometry `start`): a short gap is closed by holding the first pose.
      const double gap = (span.front().t_ns - t0) * 1e-9;
      const double hold = s.number("gt-hold-start", 0.25);
      char buf[200];
      if (gap <= hold) {
        BodyPose first = span.front();
        first.t_ns = t0;
        span.insert(span.begin(), first);
        std::snprintf(buf, sizeof buf,
                      "the ground truth starts %.3f s after the first frame: its first pose is "
                      "held back to the first frame (--gt-hold-start %g s)",
                      gap, hold);
      } else {
        std::snprintf(buf, sizeof buf,
                      "the ground truth starts %.3f s after the first frame (more than "
                      "--gt-hold-start %g s): the VO graphs start at the origin, not at it",
                      gap, hold);
      }
      plan.notes.push_back(buf);
    }
    for (const BodyPose& p : span) {
      msg::Pose2D pose;
      pose.x = p.x;
      pose.y = p.y;
      pose.theta = p.theta;
      fail(w.write_groundtruth(p.t_ns, pose));
    }
    gt_written = span.size();
  }
  fail(w.write_calibration(io::kDown, calib));
  io::DatasetInfo info;
  info.name = s.text("name", out_dir.filename().string());
  info.generator = "furrow import";
  info.source = plan.source + (spec.empty() ? "" : " (spec " + spec.string() + ")");
  info.frames = "body: x forward, y left, z up, origin at the axle centre on the ground; world: "
                "the ground truth's, z up";
  if (height) {
    mount.z = *height;
    info.cameras[io::kDown] = mount;
  } else {
    plan.notes.push_back("no --height: dataset.yaml has no camera mounting, so the VO graphs "
                         "will ask for it (--var camera.height=..., down.camera.height=...)");
  }
  fail(w.finish(info));

  // Report.
  const double span_s = (plan.frames.back().stamp - plan.frames.front().stamp) * 1e-9;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "furrow import: %s -> %s: %zu frames %dx%d over %.3f s (%.2f fps), %zu ground-truth "
                "poses of %zu rows, f = %.1f px, c = (%.1f, %.1f)",
                plan.source.c_str(), out_dir.string().c_str(), plan.frames.size(), size.width,
                size.height, span_s,
                span_s > 0 ? (plan.frames.size() - 1) / span_s : 0.0, gt_written, plan.gt_rows,
                calib.camera_matrix(0, 0), calib.camera_matrix(0, 2), calib.camera_matrix(1, 2));
  out << buf << "\n";
  if (height) {
    std::snprintf(buf, sizeof buf,
                  "  camera mounting: height %.3f m, ahead %.3f m, lateral %.3f m, yaw %.1f deg, "
                  "pitch down %.1f deg",
                  mount.z, mount.x, mount.y, mount.yaw_rad / kDeg, mount.pitch_down_rad / kDeg);
    out << buf << "\n";
  }
  for (const auto& n : plan.notes) out << "  note: " << n << "\n";
  return 0;
}

}  // namespace

std::string import_usage() { return kUsage; }

int run_import_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  try {
    return run(args, out, err);
  } catch (const UsageError& e) {
    err << "furrow import: " << e.what() << "\n(see furrow import --help)\n";
    return 2;
  } catch (const ImportError& e) {
    err << "furrow import: " << e.what() << "\nnothing was written\n";
    return 1;
  } catch (const std::exception& e) {
    err << "furrow import: " << e.what() << "\nnothing was written\n";
    return 1;
  }
}

}  // namespace furrow::importer
