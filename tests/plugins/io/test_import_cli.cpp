// SPDX-License-Identifier: Apache-2.0
// `furrow import` end to end (furrow::importer::run_import_cli in-process) on small recordings made
// here with known motion: a downward camera over a texture, frames named test9.png, test10.png
// (natural order), a motion-capture log of the camera that records the frame being taken, a TUM
// trajectory with a time offset, a video, an EuRoC folder and a TUM RGB-D folder. The dataset
// written must hold the frames in order, the right stamps, the body's ground truth and the mounting.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "import_cli.hpp"
#include "import_test_folder.hpp"
#include "io/dataset.hpp"

namespace furrow::importer {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr int kW = 160, kH = 120;
constexpr double kF = 150.0, kHeight = 0.5;

struct Truth {
  double t, x, y, theta;  // body = camera (ahead 0), image top along theta
};

// The body's motion: forward at 0.3 m/s, heading 0.5 sin(2 pi 0.5 t) (so that heading increments
// vary and a time offset is observable).
Truth truth_at(double t) {
  const double th = 0.5 * std::sin(2 * kPi * 0.5 * t);
  // Integrate the position numerically (small steps) for a smooth path.
  double x = 0, y = 0;
  const int n = static_cast<int>(std::max(1.0, t / 0.001));
  const double dt = t / n;
  for (int i = 0; i < n; ++i) {
    const double a = 0.5 * std::sin(2 * kPi * 0.5 * (i + 0.5) * dt);
    x += 0.3 * std::cos(a) * dt;
    y += 0.3 * std::sin(a) * dt;
  }
  return {t, x, y, th};
}

cv::Mat texture() {
  static const cv::Mat tex = [] {
    cv::Mat n(1024, 1024, CV_32F);
    cv::RNG rng(3);
    rng.fill(n, cv::RNG::UNIFORM, 0.0, 255.0);
    cv::GaussianBlur(n, n, cv::Size(0, 0), 2.0);
    cv::normalize(n, n, 0, 255, cv::NORM_MINMAX);
    cv::Mat t;
    n.convertTo(t, CV_8U);
    return t;
  }();
  return tex;
}

// What a downward camera (image top = heading, f = kF, centre (w-1)/2) sees at the pose.
cv::Mat render(const Truth& p) {
  cv::Mat mx(kH, kW, CV_32F), my(kH, kW, CV_32F);
  const double c = std::cos(p.theta), s = std::sin(p.theta);
  const double cx = 0.5 * (kW - 1), cy = 0.5 * (kH - 1), texel = 0.002;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const double bx = -(v - cy) * kHeight / kF, by = -(u - cx) * kHeight / kF;
      const double wx = p.x + c * bx - s * by + 0.5, wy = p.y + s * bx + c * by + 1.0;
      mx.at<float>(v, u) = static_cast<float>(wx / texel);
      my.at<float>(v, u) = static_cast<float>(wy / texel);
    }
  }
  cv::Mat out;
  cv::remap(texture(), out, mx, my, cv::INTER_LINEAR, cv::BORDER_REFLECT_101);
  return out;
}

struct ImportRun {
  int status = -1;
  std::string out, err;
};

ImportRun import(const std::vector<std::string>& args) {
  std::ostringstream o, e;
  ImportRun r;
  r.status = run_import_cli(args, o, e);
  r.out = o.str();
  r.err = e.str();
  return r;
}

struct Row {
  std::int64_t t_ns;
  double x, y, theta;
};

std::vector<Row> read_tum(const fs::path& f) {
  std::vector<Row> v;
  std::ifstream in(f);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    std::string t;
    double x, y, z, qx, qy, qz, qw;
    s >> t >> x >> y >> z >> qx >> qy >> qz >> qw;
    v.push_back({*io::parse_tum_time(t), x, y, 2 * std::atan2(qz, qw)});
  }
  return v;
}

std::vector<std::int64_t> read_stamps(const fs::path& f) {
  std::vector<std::int64_t> v;
  std::ifstream in(f);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) v.push_back(std::stoll(line.substr(line.find(',') + 1)));
  return v;
}

double wrap(double a) { return std::atan2(std::sin(a), std::cos(a)); }

class ImportCli : public test::ImportFolder {
 protected:
  // Frames test<first>.png ... at 30 fps from t = 1 s (not zero-padded).
  std::vector<Truth> frames(int n, int first = 5) {
    fs::create_directories(dir_ / "images");
    std::vector<Truth> v;
    for (int k = 0; k < n; ++k) {
      const Truth p = truth_at(1.0 + k / 30.0);
      cv::imwrite((dir_ / "images" / ("test" + std::to_string(first + k) + ".png")).string(), render(p));
      v.push_back(p);
    }
    return v;
  }
};

// The motion-capture log of the camera, as ../shared/data/real/opticflow_direct_dev/mocap.csv
// writes it: 500 Hz rows of time, the index of the frame being taken (logged from `latency`
// after its exposure), position, and the quaternion without qw; at mocap yaw 0 the image top
// points along mocap -x. Index `skip` is never logged.
std::string mocap_log(const std::vector<Truth>& fr, int first, double latency, int skip,
                      bool mirror = false) {
  std::ostringstream o;
  o << "time_s,frame,x_m,y_m,z_m,qx,qy,qz\n";
  o.precision(10);
  for (int k = 0; k <= 2500; ++k) {
    const double t = k / 500.0;
    int frame = first - 1;  // before the first frame is taken: an index without an image
    for (std::size_t i = 0; i < fr.size(); ++i) {
      if (fr[i].t + latency <= t + 1e-12) frame = first + static_cast<int>(i);
    }
    if (frame == skip) frame = skip - 1;
    const Truth p = truth_at(t);
    double yaw = wrap(p.theta - kPi);  // image top = mocap -x turned by yaw
    if (mirror) yaw = -yaw;
    o << t << "," << frame << "," << p.x << "," << (mirror ? -p.y : p.y) << ","
      << kHeight + 0.013 << ",0,0,"
      << std::sin(yaw / 2) * (std::cos(yaw / 2) < 0 ? -1 : 1) << "\n";
  }
  return o.str();
}

TEST_F(ImportCli, ImageFolderWithAMotionCaptureLogOfTheFrameBeingTaken) {
  const int first = 5;
  const std::vector<Truth> fr = frames(40, first);
  write("mocap.csv", mocap_log(fr, first, 0.08, first + 10));
  const fs::path out = dir_ / "dataset";
  const ImportRun r = import({"--images", (dir_ / "images").string(), "--gt", (dir_ / "mocap.csv").string(),
                        "--gt-columns", "t=time_s,x=x_m,y=y_m,z=z_m,qx=qx,qy=qy,qz=qz",
                        "--gt-frame-column", "frame", "--latency", "0.08", "--gt-forward", "-x",
                        "--focal", "150", "--height", "gt-median", "--floor-z", "0.013",
                        "--out", out.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("40 frames 160x120"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("1 of 40 frame indices are never logged"), std::string::npos) << r.out;
  // Frames in natural order (test5 .. test44), stamps = exposure times (within the 2 ms log
  // period; the skipped index is interpolated).
  const auto stamps = read_stamps(out / "down" / "timestamps.csv");
  ASSERT_EQ(stamps.size(), 40u);
  for (int k = 0; k < 40; ++k) {
    EXPECT_NEAR(stamps[k] * 1e-9, fr[k].t, 0.0021) << k;
    cv::Mat a = cv::imread((out / "down" / cv::format("%06d.png", k)).string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(cv::norm(a, render(fr[k]), cv::NORM_INF), 0.0) << "frame " << k << " out of order";
  }
  // Ground truth: the body's pose (the image top's heading), within the frames' span.
  const auto gt = read_tum(out / "groundtruth.tum");
  ASSERT_GT(gt.size(), 500u);
  EXPECT_EQ(gt.front().t_ns, stamps.front());
  EXPECT_EQ(gt.back().t_ns, stamps.back());
  for (const Row& g : gt) {
    const Truth p = truth_at(g.t_ns * 1e-9);
    ASSERT_NEAR(wrap(g.theta - p.theta), 0.0, 2e-3) << g.t_ns;
    ASSERT_NEAR(g.x, p.x, 1e-3);
    ASSERT_NEAR(g.y, p.y, 1e-3);
  }
  // Mounting and intrinsics.
  const auto info = io::read_dataset_info(out);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->generator, "furrow import");
  ASSERT_EQ(info->cameras.count("down"), 1u);
  EXPECT_NEAR(info->cameras.at("down").z, kHeight, 1e-9);
  EXPECT_NEAR(info->cameras.at("down").pitch_down_rad, kPi / 2, 1e-12);
  const auto calib = io::load_calibration(out / "calib" / "down.yaml");
  ASSERT_TRUE(calib);
  EXPECT_DOUBLE_EQ(calib->camera_matrix(0, 0), 150.0);
  EXPECT_DOUBLE_EQ(calib->camera_matrix(0, 2), 79.5);
  EXPECT_DOUBLE_EQ(calib->camera_matrix(1, 2), 59.5);
}

TEST_F(ImportCli, TheSameFromASpecFileAndTheOffsetEstimateFindsTheLatency) {
  const int first = 5;
  const std::vector<Truth> fr = frames(90, first);
  write("mocap.csv", mocap_log(fr, first, 0.08, -1));
  // The spec forgets the latency: the stamps are 80 ms late, the estimate finds -0.08 s.
  const fs::path spec = write("rec.import.yaml",
                              "images: images\ngt: mocap.csv\n"
                              "gt-columns: {t: time_s, x: x_m, y: y_m, z: z_m, qx: qx, qy: qy, qz: qz}\n"
                              "gt-frame-column: frame\ngt-forward: -x\nfocal: 150\nheight: 0.5\n"
                              "estimate-offset: true\n");
  const ImportRun r = import({spec.string(), "--out", (dir_ / "ds").string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto pos = r.out.find("time offset estimated: ground truth = image time ");
  ASSERT_NE(pos, std::string::npos) << r.out;
  const double offset = std::stod(r.out.substr(pos + 49, 8));
  EXPECT_NEAR(offset, -0.08, 0.01) << r.out;
  // A world mirrored against the images (y and the yaw flipped) is caught by the same estimate.
  write("mirrored.csv", mocap_log(fr, first, 0.08, -1, true));
  const ImportRun bad = import({spec.string(), "--gt", (dir_ / "mirrored.csv").string(), "--out",
                          (dir_ / "ds2").string(), "--quiet"});
  EXPECT_EQ(bad.status, 1);
  EXPECT_NE(bad.err.find("the images turn against the ground truth's heading"), std::string::npos)
      << bad.err;
  EXPECT_FALSE(fs::exists(dir_ / "ds2"));
}

TEST_F(ImportCli, FpsStampsATumTrajectoryAndAKnownOffset) {
  const std::vector<Truth> fr = frames(90, 0);
  // TUM trajectory of the body on a clock 0.25 s ahead of the images' (t_gt = t_img + 0.25).
  std::ostringstream tum;
  tum.precision(12);
  for (int k = 0; k <= 400; ++k) {
    const Truth p = truth_at(k / 100.0);
    tum << p.t + 0.25 << " " << p.x << " " << p.y << " 0 0 0 " << std::sin(p.theta / 2) << " "
        << std::cos(p.theta / 2) << "\n";
  }
  write("gt.tum", tum.str());
  const fs::path out = dir_ / "ds";
  const ImportRun r = import({"--images", (dir_ / "images").string(), "--fps", "30", "--start", "1",
                        "--gt", (dir_ / "gt.tum").string(), "--gt-pose", "body",
                        "--estimate-offset", "--focal", "150", "--height", "0.5", "--out",
                        out.string(), "--quiet"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto pos = r.out.find("ground truth = image time ");
  ASSERT_NE(pos, std::string::npos) << r.out;
  EXPECT_NEAR(std::stod(r.out.substr(pos + 26, 8)), 0.25, 0.01) << r.out;
  const auto gt = read_tum(out / "groundtruth.tum");
  for (const Row& g : gt) {
    ASSERT_NEAR(wrap(g.theta - truth_at(g.t_ns * 1e-9).theta), 0.0, 0.01);
  }
}

TEST_F(ImportCli, AVideoFile) {
  const std::vector<Truth> fr = frames(20, 0);
  const fs::path video = dir_ / "rec.avi";
  {
    cv::VideoWriter w(video.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'),
                      25.0, cv::Size(kW, kH), false);
    ASSERT_TRUE(w.isOpened());
    for (const Truth& p : fr) w.write(render(p));
  }
  const fs::path out = dir_ / "ds";
  const ImportRun r = import({"--video", video.string(), "--grey", "--focal", "150", "--out", out.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stamps = read_stamps(out / "down" / "timestamps.csv");
  ASSERT_EQ(stamps.size(), 20u);
  EXPECT_NEAR((stamps[10] - stamps[0]) * 1e-9, 10 / 25.0, 1e-3);  // the container's 25 fps
  EXPECT_NE(r.out.find("no --height"), std::string::npos) << r.out;
  EXPECT_FALSE(io::read_dataset_info(out)->cameras.count("down"));
}

TEST_F(ImportCli, EurocFolder) {
  const std::vector<Truth> fr = frames(10, 0);
  const fs::path mav = dir_ / "MH_00" / "mav0";
  fs::create_directories(mav / "cam0" / "data");
  std::ostringstream csv, gt;
  csv << "#timestamp [ns],filename\n";
  gt << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n";
  gt.precision(12);
  for (int k = 0; k < 10; ++k) {
    const long long t = 1403636579763555584LL + k * 50000000LL;
    csv << t << "," << t << ".png\n";
    fs::copy_file(dir_ / "images" / ("test" + std::to_string(k) + ".png"), mav / "cam0" / "data" / (std::to_string(t) + ".png"));
  }
  for (int k = -5; k < 60; ++k) {
    const long long t = 1403636579763555584LL + k * 10000000LL;
    gt << t << "," << 0.01 * k << ",0,1," << std::cos(0.05) << ",0,0," << std::sin(0.05) << "\n";
  }
  write("MH_00/mav0/cam0/data.csv", csv.str());
  write("MH_00/mav0/state_groundtruth_estimate0/data.csv", gt.str());
  write("MH_00/mav0/cam0/sensor.yaml",
        "camera_model: pinhole\nintrinsics: [150, 150, 79.5, 59.5]\ndistortion_model: radial-tangential\n"
        "distortion_coefficients: [0, 0, 0, 0]\nresolution: [160, 120]\n");
  const fs::path out = dir_ / "ds";
  const ImportRun r = import({"--euroc", (dir_ / "MH_00").string(), "--height", "1", "--out", out.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stamps = read_stamps(out / "down" / "timestamps.csv");
  ASSERT_EQ(stamps.size(), 10u);
  EXPECT_EQ(stamps[3], 1403636579763555584LL + 150000000LL);
  const auto g = read_tum(out / "groundtruth.tum");
  ASSERT_FALSE(g.empty());
  EXPECT_NEAR(g.front().theta, 0.1, 1e-9);  // body x axis, 2 * 0.05 rad
  EXPECT_NEAR(g.back().x, 0.45, 1e-9);
}

TEST_F(ImportCli, TumRgbdFolder) {
  frames(6, 0);
  std::ostringstream rgb, gt;
  rgb << "# color images\n# timestamp filename\n";
  for (int k = 0; k < 6; ++k) {
    const std::string t = "1305031102." + std::to_string(175304 + 33333 * k);
    rgb << t << " rgb/" << t << ".png\n";
    fs::create_directories(dir_ / "fr1" / "rgb");
    fs::copy_file(dir_ / "images" / ("test" + std::to_string(k) + ".png"), dir_ / "fr1" / "rgb" / (t + ".png"));
  }
  gt << "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  // The colour camera looking along world +x (optical frame: x right = -y, y down = -z).
  for (int k = 0; k < 40; ++k) {
    gt << "1305031102." << 150000 + 10000 * k << " 1 2 1.5 -0.5 0.5 -0.5 0.5\n";
  }
  write("fr1/rgb.txt", rgb.str());
  write("fr1/groundtruth.txt", gt.str());
  const ImportRun r = import({"--tum-rgbd", (dir_ / "fr1").string(), "--focal", "150", "--out", (dir_ / "ds").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto stamps = read_stamps(dir_ / "ds" / "down" / "timestamps.csv");
  ASSERT_EQ(stamps.size(), 6u);
  EXPECT_EQ(stamps[1], 1305031102208637000LL);
  const auto g = read_tum(dir_ / "ds" / "groundtruth.tum");
  ASSERT_FALSE(g.empty());
  EXPECT_NEAR(g.front().theta, 0.0, 1e-9);  // heading of the optical axis
  EXPECT_NEAR(g.front().x, 1.0, 1e-9);
  EXPECT_NEAR(g.front().y, 2.0, 1e-9);
}

TEST_F(ImportCli, MalformedInputsNameTheFileAndLine) {
  frames(5, 0);
  const std::string images = (dir_ / "images").string();
  const std::string out = (dir_ / "ds").string();
  struct Case {
    std::vector<std::string> args;
    int status;
    std::vector<std::string> pieces;
  };
  write("mocap_bad.csv", "time_s,frame,x_m,y_m\n0.0,0,0,0\n0.1,1,zero,0\n");
  write("mocap_back.csv", "time_s,frame,x_m,y_m\n0.0,0,0,0\n0.1,3,0,0\n0.2,2,0,0\n");
  write("short.tum", "1 2 3\n");
  write("stamps3.csv", "t\n1\n2\n3\n");
  write("stamps_back.csv", "t\n1\n2\n3\n2.5\n5\n");
  write("spec.yaml", "images: images\nfocal: 150\nheigth: 0.5\n");
  const std::vector<Case> cases = {
      {{"--images", images, "--fps", "30", "--gt", (dir_ / "mocap_bad.csv").string(), "--gt-columns",
        "t=time_s,x=x_m,y=y_m,yaw=1", "--focal", "150", "--out", out},
       1, {"mocap_bad.csv:3", "'zero' is not a number"}},
      {{"--images", images, "--gt", (dir_ / "mocap_back.csv").string(), "--gt-columns",
        "t=time_s,x=x_m,y=y_m", "--gt-frame-column", "frame", "--focal", "150", "--out", out},
       1, {"mocap_back.csv:4", "goes back"}},
      {{"--images", images, "--fps", "30", "--gt", (dir_ / "short.tum").string(), "--focal", "150", "--out", out},
       1, {"short.tum:1", "8"}},
      {{"--images", images, "--stamps", (dir_ / "stamps3.csv").string(), "--focal", "150", "--out", out},
       1, {"stamps3.csv", "3 stamps for 5 frames"}},
      {{"--images", images, "--stamps", (dir_ / "stamps_back.csv").string(), "--focal", "150", "--out", out},
       1, {"test3.png", "not after", "test2.png"}},
      {{(dir_ / "spec.yaml").string(), "--out", out}, 1, {"spec.yaml:3", "unknown key 'heigth'"}},
      {{"--images", images, "--fps", "30", "--out", out}, 2, {"no camera intrinsics"}},
      {{"--images", images, "--focal", "150", "--out", out}, 2, {"need stamps"}},
      {{"--images", images, "--video", "x.avi", "--out", out}, 2, {"exactly one of"}},
      {{"--images", images, "--fps", "thirty", "--focal", "150", "--out", out}, 1, {"--fps", "must be a number"}},
      {{"--images", images, "--fps", "30", "--focal", "150"}, 2, {"--out DIR is required"}},
      {{"--images", images, "--fps", "30", "--focal", "150", "--bogus", "--out", out}, 2, {"unknown option '--bogus'"}},
      {{"--images", (dir_ / "nothing").string(), "--fps", "30", "--focal", "150", "--out", out}, 1, {"no such folder"}},
  };
  for (const Case& c : cases) {
    const ImportRun r = import(c.args);
    EXPECT_EQ(r.status, c.status) << r.err;
    for (const auto& p : c.pieces) EXPECT_NE(r.err.find(p), std::string::npos) << r.err << "\n  lacks: " << p;
    EXPECT_FALSE(fs::exists(out)) << "a failed import left " << out;
  }
  const ImportRun h = import({"--help"});
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("Examples:"), std::string::npos);
}

}  // namespace
}  // namespace furrow::importer
