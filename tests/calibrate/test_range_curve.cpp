// SPDX-License-Identifier: Apache-2.0
// Disparity -> range curve fit of thesis 5.5.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "furrow/calibrate/calibration.hpp"
#include "test_data.hpp"

namespace {

using namespace furrow::calibrate;

// Stereo station of thesis 5.2: f = 700 px, B = 0.40 m, a small principal-point offset.
std::vector<RangeSample> station_samples(double noise_m, unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, noise_m);
  std::vector<RangeSample> s;
  for (double z = 1.0; z <= 15.0; z += 0.5) {
    const double d = 700.0 * 0.40 / z + 2.0;
    s.push_back({d, z + n(rng)});
  }
  return s;
}

TEST(RangeCurve, InverseModelRecoversFocalBaselineAndOffset) {
  std::string error;
  const auto c = fit_range_curve(station_samples(0.0), CurveModel::kInverse, &error);
  ASSERT_TRUE(c) << error;
  ASSERT_EQ(c->coefficients.size(), 3u);
  EXPECT_NEAR(c->coefficients[0], 280.0, 1e-6);
  EXPECT_NEAR(c->coefficients[1], 2.0, 1e-8);
  EXPECT_EQ(c->coefficients[2], 0.0);
  EXPECT_NEAR(c->r_squared, 1.0, 1e-12);
  EXPECT_NEAR(*c->range(280.0 / 10.0 + 2.0), 10.0, 1e-9);
}

TEST(RangeCurve, NoisyMeasurementsGiveHighRSquared) {
  std::string error;
  const auto c = fit_range_curve(station_samples(0.1), CurveModel::kInverse, &error);
  ASSERT_TRUE(c) << error;
  EXPECT_NEAR(c->coefficients[0], 280.0, 280.0 * 0.03);
  EXPECT_GT(c->r_squared, 0.98);  // the thesis reports 0.98
  EXPECT_LT(c->rmse_m, 0.2);
  const auto p = fit_range_curve(station_samples(0.1), CurveModel::kPoly2, &error);
  ASSERT_TRUE(p) << error;
  EXPECT_LT(p->r_squared, c->r_squared) << "a parabola fits 1/d worse than the inverse law";
}

TEST(RangeCurve, UndefinedOutsideTheModelNeverNaN) {
  std::string error;
  const auto c = fit_range_curve(station_samples(0.0), CurveModel::kInverse, &error);
  ASSERT_TRUE(c);
  EXPECT_FALSE(c->range(1.0));  // d < d0
  EXPECT_FALSE(c->range(std::nan("")));
  EXPECT_FALSE(c->range(INFINITY));
}

TEST(RangeCurve, DegenerateInputIsAnError) {
  std::string error;
  EXPECT_FALSE(fit_range_curve({{10, 5}, {10, 6}}, CurveModel::kInverse, &error));
  EXPECT_NE(error.find("at least 3"), std::string::npos) << error;
  EXPECT_FALSE(fit_range_curve({{10, 5}, {10, 6}, {10, 7}, {10, 8}}, CurveModel::kInverse, &error));
  EXPECT_NE(error.find("different disparities"), std::string::npos) << error;
  // Range growing with disparity is not an inverse law.
  EXPECT_FALSE(fit_range_curve({{10, 1}, {20, 2}, {30, 3}}, CurveModel::kInverse, &error));
  EXPECT_NE(error.find("does not fit"), std::string::npos) << error;
}

TEST(RangeCurve, CsvAndYamlRoundTrip) {
  const auto dir = furrow::test::binary_dir() / "tests";
  const std::string csv = (dir / "range_pairs.csv").string();
  {
    std::ofstream f(csv);
    f << "disparity_px,range_m\n# station, 2011-05-10\n";
    for (const auto& s : station_samples(0.05)) f << s.disparity << "," << s.range << "\n";
  }
  std::string error;
  const auto samples = read_range_csv(csv, &error);
  ASSERT_TRUE(samples) << error;
  EXPECT_EQ(samples->size(), station_samples(0).size());
  const auto c = fit_range_curve(*samples, CurveModel::kInverse, &error);
  ASSERT_TRUE(c);
  const std::string yaml = (dir / "range_curve.yaml").string();
  ASSERT_TRUE(save_range_curve_yaml(*c, yaml, &error)) << error;
  const auto back = load_range_curve_yaml(yaml, &error);
  ASSERT_TRUE(back) << error;
  EXPECT_EQ(back->model, CurveModel::kInverse);
  EXPECT_DOUBLE_EQ(back->coefficients[0], c->coefficients[0]);
  EXPECT_DOUBLE_EQ(back->disparity_max, c->disparity_max);
  EXPECT_DOUBLE_EQ(back->r_squared, c->r_squared);

  const std::string bad = (dir / "range_bad.csv").string();
  std::ofstream(bad) << "disparity,range\n30,9.5\n31;9.1\n";
  EXPECT_FALSE(read_range_csv(bad, &error));
  EXPECT_NE(error.find("range_bad.csv:3"), std::string::npos) << error;
}

}  // namespace
