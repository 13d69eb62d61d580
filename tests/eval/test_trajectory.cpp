// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <sstream>

#include "eval_test_util.hpp"
#include "furrow/eval/trajectory.hpp"

namespace furrow::eval {
namespace {

using test::kPi;

std::string error_of(const std::string& text, const std::string& name = "x.tum") {
  std::istringstream in(text);
  try {
    parse_tum(in, name);
  } catch (const EvalError& e) {
    return e.what();
  }
  return "";
}

TEST(Tum, ParsesCommentsBlankLinesTabsAndExactStamps) {
  std::istringstream in(
      "# timestamp tx ty tz qx qy qz qw\n"
      "\n"
      "1305031102.175304 1 2 3 0 0 0 1   # trailing comment\n"
      "1305031102.2\t-1.5\t0.25\t0\t0 0 0.7071067811865476 0.7071067811865476\r\n");
  const Trajectory t = parse_tum(in, "a.tum");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].t_ns, 1305031102175304000LL);  // a double would round this
  EXPECT_EQ(t[1].t_ns, 1305031102200000000LL);
  EXPECT_DOUBLE_EQ(t[0].x, 1.0);
  EXPECT_DOUBLE_EQ(t[0].z, 3.0);
  EXPECT_DOUBLE_EQ(t[0].yaw, 0.0);
  EXPECT_NEAR(t[1].yaw, kPi / 2, 1e-12);
  EXPECT_DOUBLE_EQ(t[1].x, -1.5);
}

TEST(Tum, SecondsParsing) {
  std::int64_t v = 0;
  ASSERT_TRUE(parse_seconds_to_ns("0.000000001", &v));
  EXPECT_EQ(v, 1);
  ASSERT_TRUE(parse_seconds_to_ns("-2.5", &v));
  EXPECT_EQ(v, -2500000000LL);
  ASSERT_TRUE(parse_seconds_to_ns("12", &v));
  EXPECT_EQ(v, 12000000000LL);
  ASSERT_TRUE(parse_seconds_to_ns("1.0000000005", &v));  // 10th digit rounds
  EXPECT_EQ(v, 1000000001LL);
  ASSERT_TRUE(parse_seconds_to_ns("1.5e3", &v));
  EXPECT_EQ(v, 1500000000000LL);
  EXPECT_FALSE(parse_seconds_to_ns("", &v));
  EXPECT_FALSE(parse_seconds_to_ns(".", &v));
  EXPECT_FALSE(parse_seconds_to_ns("1.2.3", &v));
  EXPECT_FALSE(parse_seconds_to_ns("abc", &v));
  EXPECT_FALSE(parse_seconds_to_ns("99999999999999", &v));  // beyond int64 ns
  EXPECT_EQ(format_ns_as_seconds(1305031102175304000LL), "1305031102.175304000");
  EXPECT_EQ(format_ns_as_seconds(-1), "-0.000000001");
}

TEST(Tum, YawFromQuaternionAndWrap) {
  const double a = 2.5;
  EXPECT_NEAR(yaw_from_quaternion(0, 0, std::sin(a / 2), std::cos(a / 2)), a, 1e-12);
  EXPECT_NEAR(yaw_from_quaternion(0, 0, std::sin(-a / 2), std::cos(-a / 2)), -a, 1e-12);
  EXPECT_NEAR(wrap_angle(3 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_angle(-3 * kPi / 2), kPi / 2, 1e-12);
  // A rolled and pitched body keeps its heading.
  // q = qz(0.4) * qy(0.1) * qx(0.2)
  const double cz = std::cos(0.2), sz = std::sin(0.2), cy = std::cos(0.05), sy = std::sin(0.05),
               cx = std::cos(0.1), sx = std::sin(0.1);
  const double qw = cz * cy * cx + sz * sy * sx, qx = cz * cy * sx - sz * sy * cx,
               qy = cz * sy * cx + sz * cy * sx, qz = sz * cy * cx - cz * sy * sx;
  EXPECT_NEAR(yaw_from_quaternion(qx, qy, qz, qw), 0.4, 1e-12);
}

TEST(Tum, WriteReadRoundTrip) {
  const test::TempDir dir("roundtrip");
  Trajectory t = {StampedPose2::planar(1305031102175304001LL, 0.1, -2.0 / 3.0, 3.0),
                  StampedPose2::planar(1305031102275304001LL, 1e-7, 12345.678, -3.1)};
  t[1].z = 0.5;
  const auto path = dir.path() / "rt.tum";
  write_tum(path, t, "two poses\nsecond line");
  const Trajectory r = read_tum(path);
  ASSERT_EQ(r.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(r[k].t_ns, t[k].t_ns);
    EXPECT_DOUBLE_EQ(r[k].x, t[k].x);
    EXPECT_DOUBLE_EQ(r[k].y, t[k].y);
    EXPECT_DOUBLE_EQ(r[k].z, t[k].z);
    EXPECT_NEAR(r[k].yaw, t[k].yaw, 1e-12);
    EXPECT_NEAR(r[k].qz, t[k].qz, 1e-15);
  }
}

TEST(Tum, EmptyFileNamesFile) {
  const test::TempDir dir("empty");
  const auto path = dir.file("empty.tum", "");
  try {
    read_tum(path);
    FAIL() << "no error";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()), path.string() +
                                         ":1: file is empty, expected TUM poses "
                                         "'t x y z qx qy qz qw'");
  }
  EXPECT_EQ(error_of("# only\n\n# comments\n"), "x.tum:3: no poses, only comments or blank lines");
}

TEST(Tum, MissingFileIsClear) {
  try {
    read_tum("/nonexistent/dir/est.tum");
    FAIL() << "no error";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/dir/est.tum: cannot open (no such file)");
  }
}

TEST(Tum, MalformedLinesNameFileAndLine) {
  const std::string ok = "# header\n1 0 0 0 0 0 0 1\n";
  EXPECT_EQ(error_of(ok + "2 0 0 0 0 0 1\n"),
            "x.tum:3: expected 8 fields 't x y z qx qy qz qw', got 7");
  EXPECT_EQ(error_of(ok + "2,0,0,0,0,0,0,1\n"),
            "x.tum:3: expected 8 fields 't x y z qx qy qz qw', got 1 (fields must be separated "
            "by spaces, not commas)");
  EXPECT_EQ(error_of(ok + "2 0 abc 0 0 0 0 1\n"),
            "x.tum:3: field 3 (y) 'abc' is not a finite number");
  EXPECT_EQ(error_of(ok + "2 nan 0 0 0 0 0 1\n"),
            "x.tum:3: field 2 (x) 'nan' is not a finite number");
  EXPECT_EQ(error_of(ok + "2s 0 0 0 0 0 0 1\n"),
            "x.tum:3: timestamp '2s' is not a number of "
            "seconds");
  EXPECT_EQ(error_of(ok + "\n1 0 0 0 0 0 0 1\n"),
            "x.tum:4: timestamp 1 s does not increase (previous pose at line 2 has "
            "1.000000000 s)");
  const std::string q = error_of(ok + "2 0 0 0 1 0 0 1\n");
  EXPECT_EQ(q.rfind("x.tum:3: quaternion (qx qy qz qw) = (1 0 0 1) has norm 1.414", 0), 0u) << q;
  // Slightly off-unit quaternions (few decimals) are normalised, not rejected.
  std::istringstream in("1 0 0 0 0 0 0.7071 0.7071\n");
  const Trajectory t = parse_tum(in, "n.tum");
  EXPECT_NEAR(t[0].qz * t[0].qz + t[0].qw * t[0].qw, 1.0, 1e-15);
}

}  // namespace
}  // namespace furrow::eval
