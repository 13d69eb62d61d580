// SPDX-License-Identifier: Apache-2.0
// The pieces of `furrow import` (plugins/io/import/): natural sort, tables, stamps, ground truth and
// its frames, calibrations, the time-offset estimate. Inputs are small files written here; every
// malformed one must give an ImportError naming the file and the line.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "io/import/calibration.hpp"
#include "io/import/groundtruth.hpp"
#include "io/import/image_source.hpp"
#include "io/import/text_table.hpp"
#include "io/import/time_offset.hpp"
#include "import_test_folder.hpp"

namespace furrow::importer {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

class Files : public test::ImportFolder {
 protected:
  // Runs f, expects an ImportError whose message contains every piece.
  template <class F>
  void expect_error(F f, std::initializer_list<std::string> pieces) {
    try {
      f();
      ADD_FAILURE() << "no ImportError";
    } catch (const ImportError& e) {
      for (const auto& p : pieces) {
        EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what() << "\n  lacks: " << p;
      }
    }
  }
};

TEST(ImportNames, NaturalOrderSortsNumbersAsNumbers) {
  std::vector<std::string> v = {"test10.png", "test2.png", "test1.png", "test100.png",
                                "test20.png", "a.png", "test02.png"};
  std::sort(v.begin(), v.end(), natural_less);
  EXPECT_EQ(v, (std::vector<std::string>{"a.png", "test1.png", "test2.png", "test02.png",
                                         "test10.png", "test20.png", "test100.png"}));
  EXPECT_FALSE(natural_less("x7", "x7"));
}

TEST(ImportNames, TheNumberInAName) {
  EXPECT_EQ(number_in_name("test334.png").value(), "334");
  EXPECT_EQ(number_in_name("1403636579763555584.png").value(), "1403636579763555584");
  EXPECT_EQ(number_in_name("rgb/1305031102.175304.png").value(), "1305031102.175304");
  EXPECT_EQ(number_in_name("cam0_frame_0042.jpg").value(), "0042");
  EXPECT_FALSE(number_in_name("image.png").has_value());
}

TEST(ImportTime, DecimalSecondsAreExactNanoseconds) {
  bool ok = false;
  EXPECT_EQ(to_ns("1305031102.175304", "s", &ok), 1305031102175304000LL);
  EXPECT_TRUE(ok);
  EXPECT_EQ(to_ns("1403636579763555584", "ns", &ok), 1403636579763555584LL);
  EXPECT_EQ(to_ns("0.0040", "s", &ok), 4000000LL);
  EXPECT_EQ(to_ns("12.5", "ms", &ok), 12500000LL);
  EXPECT_EQ(to_ns("0.1234567894", "s", &ok), 123456789LL);  // 10th digit rounds
  to_ns("12x", "s", &ok);
  EXPECT_FALSE(ok);
  EXPECT_THROW(to_ns("1", "minutes", &ok), ImportError);
}

TEST_F(Files, TablesFindHeadersAndColumns) {
  const auto euroc = write("data.csv",
                           "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m]\n"
                           "1403636579763555584,4.68,-1.78\n1403636579768555520,4.69,-1.79\n");
  const TextTable t = read_table(euroc);
  ASSERT_EQ(t.rows.size(), 2u);
  EXPECT_EQ(t.column("p_RS_R_y", "y"), 2u);
  EXPECT_EQ(t.column("#timestamp [ns]", "t"), 0u);
  EXPECT_EQ(t.column("1", "x"), 1u);
  EXPECT_EQ(t.line_numbers[1], 3);
  const auto tum = write("gt.txt", "# ground truth\n# timestamp tx ty\n1.0 2 3\n1.1 2 3\n");
  const TextTable u = read_table(tum);
  EXPECT_EQ(u.header.size(), 3u);
  EXPECT_EQ(u.column("tx", "x"), 1u);
  const auto named = write("mocap.csv", "time_s,frame,x_m\n0.004,334,0.6\n");
  EXPECT_EQ(read_table(named).column("frame", "frame"), 1u);
  expect_error([&] { read_table(named).column("yaw", "yaw"); },
               {"mocap.csv", "no column 'yaw'", "time_s, frame, x_m"});
  expect_error([&] { read_table(write("ragged.csv", "a,b\n1,2\n3\n")); }, {"ragged.csv:3", "1 columns"});
  expect_error([&] { read_table(write("empty.csv", "# nothing\n")); }, {"empty.csv", "no data rows"});
  expect_error([&] { read_table(write("bad.csv", "t,x\n1,2\n2,zz\n")).number(1, 1); },
               {"bad.csv:3", "'zz' is not a number"});
}

TEST_F(Files, ImageFoldersAndLists) {
  for (const char* n : {"test10.png", "test9.png", "test100.png", "notes.txt"}) write("img/" + std::string(n), "x");
  const auto frames = list_image_folder(dir_ / "img");
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].name, "test9.png");
  EXPECT_EQ(frames[2].name, "test100.png");
  EXPECT_EQ(list_image_folder(dir_ / "img", "test1*").size(), 2u);
  expect_error([&] { list_image_folder(dir_ / "nope"); }, {"nope", "no such folder"});
  expect_error([&] { list_image_folder(dir_ / "img", "*.jpg"); }, {"no image files matching '*.jpg'"});
  const auto list = write("list.txt", "# frames\nimg/test10.png\n\nimg/missing.png\n");
  expect_error([&] { read_image_list(list); }, {"list.txt:4", "missing.png", "not found"});
}

TEST_F(Files, GroundTruthFormats) {
  const auto tum = write("gt.tum", "# t x y z qx qy qz qw\n1.5 1 2 0 0 0 0.7071067811865476 0.7071067811865476\n"
                                   "1.6 1 2 0 0 0 0 1\n");
  const auto s = read_groundtruth(tum, GtReadOptions{});
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].t_ns, 1500000000LL);
  EXPECT_NEAR(heading_of(*s[0].q, Eigen::Vector3d::UnitX(), ""), kPi / 2, 1e-12);
  expect_error([&] { read_groundtruth(write("short.tum", "1 2 3 4 5 6 7\n"), GtReadOptions{}); },
               {"short.tum:1", "TUM ground truth has 8"});
  expect_error([&] { read_groundtruth(write("back.tum", "2 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n"), GtReadOptions{}); },
               {"back.tum:2", "not after"});
  // CSV, quaternion without its scalar part.
  GtReadOptions o;
  o.format = "csv";
  o.columns = parse_columns("t=time_s,x=x_m,y=y_m,z=z_m,qx=qx,qy=qy,qz=qz");
  const auto csv = write("mocap.csv", "time_s,frame,x_m,y_m,z_m,qx,qy,qz\n"
                                      "0.004,334,0.628,0.5985,0.1275,0.0240,0.0120,0.4910\n"
                                      "0.006,335,0.628,0.5985,0.1275,0.0,0.0,0.0\n");
  const auto m = read_groundtruth(csv, o);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(m[0].q->w(), std::sqrt(1 - 0.024 * 0.024 - 0.012 * 0.012 - 0.491 * 0.491), 1e-12);
  EXPECT_NEAR(m[0].p.z(), 0.1275, 1e-12);
  o.inverse_rotation = true;  // the file's quaternion rotates world into the tracked frame
  const auto inv = read_groundtruth(csv, o);
  EXPECT_NEAR(heading_of(*inv[0].q, Eigen::Vector3d::UnitX(), ""),
              -heading_of(*m[0].q, Eigen::Vector3d::UnitX(), ""), 0.05);  // the roll is small
  EXPECT_NEAR(inv[0].q->z(), -m[0].q->z(), 1e-12);
  o.inverse_rotation = false;
  const auto bad = write("bad.csv", "time_s,x_m,y_m,z_m,qx,qy,qz\n0.1,0,0,0,0.9,0.9,0\n");
  expect_error([&] { read_groundtruth(bad, o); }, {"bad.csv:2", "qw = sqrt(1 - |v|^2) does not exist"});
  GtReadOptions y;
  y.format = "csv";
  y.columns = parse_columns("t=0,x=1,y=2,yaw=3");
  y.yaw_unit = "deg";
  const auto yaw = read_groundtruth(write("yaw.csv", "0,0,0,90\n1,1,0,180\n"), y);
  EXPECT_NEAR(*yaw[0].yaw, kPi / 2, 1e-12);
  EXPECT_THROW(parse_columns("t=0,speed=4"), ImportError);
  // EuRoC: scalar part first.
  GtReadOptions e;
  e.format = "euroc";
  const auto eu = read_groundtruth(
      write("state.csv", "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n"
                         "1403636580838555648,4.688,-1.786,0.783,0.7071067811865476,0,0,0.7071067811865476\n"),
      e);
  EXPECT_EQ(eu[0].t_ns, 1403636580838555648LL);
  EXPECT_NEAR(heading_of(*eu[0].q, Eigen::Vector3d::UnitX(), ""), kPi / 2, 1e-12);
}

TEST_F(Files, FrameStampsFromALogOfTheFrameBeingTaken) {
  // Frame 10 is taken at 1.00 s, 11 at 1.02 s, 12 is never logged, 13 at 1.06 s.
  const auto log = write("log.csv", "time_s,frame\n0.998,9\n1.000,10\n1.002,10\n1.020,11\n1.060,13\n1.062,13\n");
  const TextTable t = read_table(log);
  std::size_t filled = 0;
  const auto st = stamps_from_frame_log(t, "time_s", "frame", "s", 0.08, {10, 11, 12, 13, 14}, &filled);
  EXPECT_EQ(filled, 2u);  // 12 between 11 and 13, 14 after 13
  EXPECT_EQ(st.at(10), 920000000LL);
  EXPECT_EQ(st.at(11), 940000000LL);
  EXPECT_EQ(st.at(12), 960000000LL);
  EXPECT_EQ(st.at(14), 1000000000LL);  // extrapolated at 20 ms per index
  const auto back = write("back.csv", "time_s,frame\n1.0,10\n1.1,12\n1.2,11\n");
  expect_error([&] { stamps_from_frame_log(read_table(back), "time_s", "frame", "s", 0, {10}, nullptr); },
               {"back.csv:4", "frame index 11 goes back from 12"});
}

TEST(ImportFrames, ACameraPoseBecomesTheBodyPose) {
  // Camera at (2, 1), its -x axis (the image top) pointing along world +y: heading pi/2. The
  // camera is 0.5 m ahead of the axle: the body origin is 0.5 m behind it along the heading.
  GtSample s;
  s.p = Eigen::Vector3d(2, 1, 0.6);
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitZ()));
  s.where = "x:1";
  BodyFrameOptions o;
  o.forward_axis = -Eigen::Vector3d::UnitX();
  o.ahead = 0.5;
  const auto b = to_body_poses({s}, o);
  EXPECT_NEAR(b[0].theta, kPi / 2, 1e-12);
  EXPECT_NEAR(b[0].x, 2.0, 1e-12);
  EXPECT_NEAR(b[0].y, 0.5, 1e-12);
  // Roll does not change the heading of the forward axis.
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitZ()) *
                           Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()));
  EXPECT_NEAR(to_body_poses({s}, o)[0].theta, kPi / 2, 1e-12);
  // The forward axis pointing down gives no heading: an error naming the row.
  s.q = Eigen::Quaterniond(Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitZ()));
  o.forward_axis = Eigen::Vector3d::UnitZ();
  try {
    to_body_poses({s}, o);
    ADD_FAILURE();
  } catch (const ImportError& e) {
    EXPECT_NE(std::string(e.what()).find("x:1"), std::string::npos);
  }
  // Heading from travel: moving along -y.
  std::vector<GtSample> v;
  for (int k = 0; k < 20; ++k) {
    GtSample g;
    g.t_ns = k * 100000000LL;
    g.p = Eigen::Vector3d(0, -0.1 * k, 0);
    v.push_back(g);
  }
  BodyFrameOptions t;
  t.tracked_is_camera = false;
  t.heading_from_travel = true;
  EXPECT_NEAR(to_body_poses(v, t)[5].theta, -kPi / 2, 1e-12);
  EXPECT_NEAR(to_body_poses(v, t)[0].theta, -kPi / 2, 1e-12);
  EXPECT_THROW(parse_axis("w"), ImportError);
  EXPECT_EQ(parse_axis("-y"), -Eigen::Vector3d::UnitY());
}

TEST_F(Files, CalibrationsInEveryFormat) {
  const auto cv = write("opencv.yaml", R"(%YAML:1.0
---
image_width: 320
image_height: 240
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 471., 0., 159.5, 0., 471., 119.5, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.1, 0.01, 0., 0., 0. ]
)");
  auto c = read_calibration(cv);
  EXPECT_EQ(c.format, "opencv");
  EXPECT_EQ(c.calib.width, 320);
  EXPECT_DOUBLE_EQ(c.calib.camera_matrix(0, 2), 159.5);
  EXPECT_DOUBLE_EQ(c.calib.distortion[0], -0.1);
  const auto ros = write("ros.yaml", R"(image_width: 640
image_height: 480
camera_name: down
camera_matrix:
  rows: 3
  cols: 3
  data: [520.9, 0, 325.1, 0, 521.0, 249.7, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.2312, -0.7849, -0.0033, -0.0001, 0.9172]
)");
  c = read_calibration(ros);
  EXPECT_EQ(c.format, "ros");
  EXPECT_DOUBLE_EQ(c.calib.camera_matrix(1, 1), 521.0);
  EXPECT_DOUBLE_EQ(c.calib.distortion[4], 0.9172);
  const auto kalibr = write("camchain.yaml", R"(cam0:
  camera_model: pinhole
  intrinsics: [458.654, 457.296, 367.215, 248.375]
  distortion_model: radtan
  distortion_coeffs: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
  resolution: [752, 480]
cam1:
  camera_model: pinhole
  intrinsics: [457.587, 456.134, 379.999, 255.238]
  distortion_model: radtan
  distortion_coeffs: [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05]
  resolution: [752, 480]
)");
  c = read_calibration(kalibr, "cam1");
  EXPECT_EQ(c.format, "kalibr");
  EXPECT_DOUBLE_EQ(c.calib.camera_matrix(0, 2), 379.999);
  EXPECT_EQ(c.calib.width, 752);
  EXPECT_DOUBLE_EQ(c.calib.distortion[4], 0.0);
  const auto euroc = write("sensor.yaml", R"(sensor_type: camera
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375]
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
)");
  c = read_calibration(euroc);
  EXPECT_EQ(c.format, "euroc");
  EXPECT_TRUE(c.has_body_T_camera);
  EXPECT_DOUBLE_EQ(c.calib.camera_matrix(0, 0), 458.654);
  // Malformed ones name the file and line.
  expect_error([&] { read_calibration(write("fish.yaml", "cam0:\n  camera_model: pinhole\n  intrinsics: [1, 1, 1, 1]\n  distortion_model: equidistant\n  resolution: [10, 10]\n")); },
               {"fish.yaml:4", "equidistant", "not supported"});
  expect_error([&] { read_calibration(write("ros_bad.yaml", "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1, 2, 3]\n")); },
               {"ros_bad.yaml:6", "9 numbers"});
  expect_error([&] { read_calibration(write("syntax.yaml", "cam0: [1, 2\n")); }, {"syntax.yaml:"});
  expect_error([&] { read_calibration(write("nocam.yaml", "cam0:\n  intrinsics: [1,1,1,1]\n  resolution: [4,4]\n"), "cam3"); },
               {"nocam.yaml", "no camera 'cam3'"});
  expect_error([&] { read_calibration(write("nok.yaml", "%YAML:1.0\n---\nimage_width: 4\n")); },
               {"nok.yaml", "camera_matrix"});
  expect_error([&] { read_calibration(write("other.yaml", "hello: world\n")); },
               {"other.yaml", "not a calibration Furrow reads"});
}

TEST(ImportOffset, RecoversAKnownOffsetAndNoticesATurnTheWrongWay) {
  // The truth turns as 0.4 sin(2 pi 0.4 t) at 500 Hz; the image heading (60 Hz, another start
  // value) sees it 0.137 s earlier on its clock: ground-truth time = image time + 0.137.
  std::vector<BodyPose> gt;
  for (int k = -1000; k <= 5000; ++k) {
    const double t = k / 500.0;
    gt.push_back({static_cast<std::int64_t>(std::llround(t * 1e9)), 0, 0,
                  wrap_pi(0.4 * std::sin(2 * kPi * 0.4 * t))});
  }
  HeadingTrack track;
  for (int k = 0; k < 420; ++k) {
    const double t = k / 60.0;
    track.t_ns.push_back(static_cast<std::int64_t>(std::llround(t * 1e9)));
    track.theta.push_back(1.0 + 0.4 * std::sin(2 * kPi * 0.4 * (t + 0.137)));
  }
  const OffsetEstimate e = estimate_time_offset(track, gt, 0.5);
  EXPECT_NEAR(e.offset_s, 0.137, 0.001);
  EXPECT_LT(e.rms_rad, 1e-3);
  EXPECT_GT(e.rms_at_zero, 0.05);
  EXPECT_FALSE(e.opposite_sense);
  for (double& th : track.theta) th = -th;
  const OffsetEstimate m = estimate_time_offset(track, gt, 0.5);
  EXPECT_TRUE(m.opposite_sense);
  EXPECT_NEAR(m.offset_s, 0.137, 0.001);
  HeadingTrack none;
  none.t_ns = {0, 1};
  none.theta = {0, 0};
  EXPECT_THROW(estimate_time_offset(none, gt, 0.5), ImportError);
}

}  // namespace
}  // namespace furrow::importer
