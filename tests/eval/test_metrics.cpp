// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <cmath>

#include "eval_test_util.hpp"
#include "furrow/eval/metrics.hpp"
#include <nlohmann/json.hpp>

#include "furrow/eval/report.hpp"

namespace furrow::eval {
namespace {

using test::kPi;
using test::make_trajectory;
using test::ns;

constexpr double kTight = 1e-9;

// 10 m x 10 m square loop (counter-clockwise from the origin), pose at arclength s.
void square_point(double s, double* x, double* y, double* yaw) {
  const double side = 10.0;
  s = std::fmod(s, 4 * side);
  const int k = std::min(3, static_cast<int>(s / side));
  const double u = s - k * side;
  switch (k) {
    case 0:
      *x = u, *y = 0, *yaw = 0;
      break;
    case 1:
      *x = side, *y = u, *yaw = kPi / 2;
      break;
    case 2:
      *x = side - u, *y = side, *yaw = kPi;
      break;
    default:
      *x = 0, *y = side - u, *yaw = -kPi / 2;
      break;
  }
}

Trajectory transformed(const Trajectory& t, const Se2& T) {
  Trajectory out;
  for (const StampedPose2& p : t) out.push_back(T.apply(p));
  return out;
}

TEST(Se2, ComposeInverseApply) {
  const Se2 a{1.0, -2.0, 0.7}, b{0.3, 0.5, -2.9};
  const Se2 i = a * a.inverse();
  EXPECT_NEAR(i.x, 0, kTight);
  EXPECT_NEAR(i.y, 0, kTight);
  EXPECT_NEAR(i.yaw, 0, kTight);
  const StampedPose2 p = StampedPose2::planar(0, 0.3, 0.5, -2.9);
  const StampedPose2 q = a.apply(p);
  const Se2 ab = a * b;
  EXPECT_NEAR(q.x, ab.x, kTight);
  EXPECT_NEAR(q.y, ab.y, kTight);
  EXPECT_NEAR(q.yaw, ab.yaw, kTight);
  // The rotated quaternion stays consistent with the yaw.
  EXPECT_NEAR(yaw_from_quaternion(q.qx, q.qy, q.qz, q.qw), q.yaw, kTight);
}

TEST(Associate, ExactInterpolatedAndAcrossTheYawWrap) {
  const Trajectory gt = {StampedPose2::planar(ns(1.0), 0, 0, 170 * kPi / 180),
                         StampedPose2::planar(ns(1.1), 1, 2, -170 * kPi / 180),
                         StampedPose2::planar(ns(1.2), 2, 2, -170 * kPi / 180)};
  const Trajectory est = {StampedPose2::planar(ns(1.0), 0, 0, 0),
                          StampedPose2::planar(ns(1.05), 0, 0, 0),
                          StampedPose2::planar(ns(1.075), 0, 0, 0)};
  const Association a = associate(est, gt);
  ASSERT_EQ(a.pairs.size(), 3u);
  EXPECT_FALSE(a.pairs[0].gt_interpolated);
  EXPECT_TRUE(a.pairs[1].gt_interpolated);
  EXPECT_NEAR(a.pairs[1].gt.x, 0.5, kTight);
  EXPECT_NEAR(a.pairs[1].gt.y, 1.0, kTight);
  EXPECT_NEAR(std::fabs(a.pairs[1].gt.yaw), kPi, kTight);  // 180 deg, not 0
  EXPECT_NEAR(a.pairs[2].gt.yaw, -175 * kPi / 180, kTight);
  EXPECT_NEAR(
      yaw_from_quaternion(a.pairs[2].gt.qx, a.pairs[2].gt.qy, a.pairs[2].gt.qz, a.pairs[2].gt.qw),
      -175 * kPi / 180, 1e-9);
  EXPECT_NEAR(a.pairs[2].gt_distance_m, std::hypot(0.75, 1.5), kTight);
}

TEST(Associate, ToleranceAtTheEndsAndGaps) {
  // 10 Hz ground truth with a 1.8 s dropout between 0.2 s and 2.0 s.
  Trajectory gt;
  for (double t : {0.0, 0.1, 0.2, 2.0, 2.1}) gt.push_back(StampedPose2::planar(ns(t), t, 0, 0));
  Trajectory est;
  for (double t : {-0.05, -0.01, 0.15, 0.21, 1.0, 1.99, 2.11, 2.2}) {
    est.push_back(StampedPose2::planar(ns(t), t, 0, 0));
  }
  const Association a = associate(est, gt, AssociationOptions{0.02, 0.0});
  EXPECT_NEAR(a.max_gap_s, 0.5, kTight);  // 5 x median period 0.1
  ASSERT_EQ(a.pairs.size(), 5u);
  EXPECT_NEAR(a.pairs[0].gt.x, 0.0, kTight);   // -0.01: nearest (start) within tolerance
  EXPECT_NEAR(a.pairs[1].gt.x, 0.15, kTight);  // interpolated
  EXPECT_NEAR(a.pairs[2].gt.x, 0.2, kTight);   // 0.21: edge of the gap, nearest
  EXPECT_FALSE(a.pairs[2].gt_interpolated);
  EXPECT_NEAR(a.pairs[3].gt.x, 2.0, kTight);  // 1.99: other edge of the gap
  EXPECT_NEAR(a.pairs[4].gt.x, 2.1, kTight);  // 2.11: nearest (end) within tolerance
  EXPECT_EQ(a.pairs[4].est.t_ns, ns(2.11));
  EXPECT_EQ(a.pairs[4].gt.t_ns, ns(2.11));
  EXPECT_EQ(a.unmatched_outside, 2u);  // -0.05 and 2.2
  EXPECT_EQ(a.unmatched_gap, 1u);      // 1.0
  // An explicit larger gap threshold interpolates across the dropout.
  const Association b = associate(est, gt, AssociationOptions{0.02, 2.0});
  EXPECT_EQ(b.unmatched_gap, 0u);
  EXPECT_EQ(b.pairs.size(), 6u);
}

TEST(Evaluate, NoOverlapIsAClearError) {
  const auto line = [](std::size_t k, double, double* x, double* y, double* yaw) {
    *x = 0.1 * static_cast<double>(k), *y = 0, *yaw = 0;
  };
  const Trajectory gt = make_trajectory(50, 10.0, line, 100.0);
  const Trajectory est = make_trajectory(50, 10.0, line, 200.0);
  try {
    evaluate(est, gt, {}, "est.tum", "gt.tum");
    FAIL() << "no error";
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()),
              "no overlap: none of the 50 poses of est.tum (t = 200.000000000 .. 204.900000000 s)"
              " matches gt.tum (t = 100.000000000 .. 104.900000000 s) within 0.02 s; at least 2 "
              "are needed (are both on the same clock and in seconds?)");
  }
}

TEST(Align, RecoversAKnownRigidTransform) {
  const Trajectory gt =
      make_trajectory(200, 10.0, [](std::size_t k, double t, double* x, double* y, double* yaw) {
        *x = 3.0 * std::cos(0.2 * t) + 0.01 * static_cast<double>(k);
        *y = 2.0 * std::sin(0.3 * t);
        *yaw = 0.5 * std::sin(0.1 * t);
      });
  const Se2 gt_T_est{3.0, -2.0, 0.7};
  const Trajectory est = transformed(gt, gt_T_est.inverse());
  const Association a = associate(est, gt);
  const Alignment al = align_se2(a.pairs);
  EXPECT_EQ(al.basis, AlignmentBasis::kPositions);
  EXPECT_NEAR(al.gt_T_est.x, 3.0, kTight);
  EXPECT_NEAR(al.gt_T_est.y, -2.0, kTight);
  EXPECT_NEAR(al.gt_T_est.yaw, 0.7, kTight);
  const EvalResult r = evaluate(est, gt);
  EXPECT_LT(r.aligned.ate.max, 1e-9);
  EXPECT_LT(r.aligned.heading.max, 1e-9);
  EXPECT_GT(r.unaligned.ate.mean, 1.0);
  EXPECT_NEAR(r.unaligned.heading.mean, 0.7, 1e-9);
}

TEST(Align, StraightLineIsNotDegenerate) {
  // Ground truth along x; the estimate is the same run drawn along 30 deg from (1, 1), with
  // +-5 cm lateral zig-zag. In 3-D Umeyama the rotation about this line would be free.
  const Trajectory gt =
      make_trajectory(101, 10.0, [](std::size_t k, double, double* x, double* y, double* yaw) {
        *x = 0.1 * static_cast<double>(k), *y = 0, *yaw = 0;
      });
  const Se2 est_T_gt{1.0, 1.0, kPi / 6};
  Trajectory est = transformed(gt, est_T_gt);
  const Association exact = associate(est, gt);
  const Alignment al = align_se2(exact.pairs);
  EXPECT_EQ(al.basis, AlignmentBasis::kPositions);
  const Se2 expected = est_T_gt.inverse();
  EXPECT_NEAR(al.gt_T_est.x, expected.x, kTight);
  EXPECT_NEAR(al.gt_T_est.y, expected.y, kTight);
  EXPECT_NEAR(al.gt_T_est.yaw, expected.yaw, kTight);

  for (std::size_t k = 0; k < est.size(); ++k) {
    const double off = (k % 2 == 0 ? 0.05 : -0.05);
    est[k].x += -std::sin(kPi / 6) * off;
    est[k].y += std::cos(kPi / 6) * off;
  }
  const Alignment noisy = align_se2(associate(est, gt).pairs);
  EXPECT_TRUE(std::isfinite(noisy.gt_T_est.yaw));
  EXPECT_NEAR(noisy.gt_T_est.yaw, expected.yaw, 1e-3);
  const EvalResult r = evaluate(est, gt);
  EXPECT_NEAR(r.aligned.ate.rmse, 0.05, 1e-3);
}

TEST(Align, StandingStillUsesHeadings) {
  const Trajectory gt = make_trajectory(
      20, 10.0,
      [](std::size_t, double, double* x, double* y, double* yaw) { *x = 5, *y = 6, *yaw = 1.0; });
  const Trajectory est = make_trajectory(
      20, 10.0,
      [](std::size_t, double, double* x, double* y, double* yaw) { *x = 0, *y = 0, *yaw = 0.7; });
  const Alignment al = align_se2(associate(est, gt).pairs);
  EXPECT_EQ(al.basis, AlignmentBasis::kHeadings);
  EXPECT_NEAR(al.gt_T_est.yaw, 0.3, kTight);
  EXPECT_NEAR(al.gt_T_est.x, 5, kTight);
  EXPECT_NEAR(al.gt_T_est.y, 6, kTight);
}

TEST(Stats, HandComputed) {
  const ErrorStats s = compute_stats({4, 1, 3, 2});
  EXPECT_EQ(s.count, 4u);
  EXPECT_NEAR(s.rmse, std::sqrt(7.5), kTight);
  EXPECT_NEAR(s.mean, 2.5, kTight);
  EXPECT_NEAR(s.median, 2.5, kTight);
  EXPECT_NEAR(s.stddev, std::sqrt(1.25), kTight);
  EXPECT_NEAR(s.min, 1, kTight);
  EXPECT_NEAR(s.max, 4, kTight);
  EXPECT_NEAR(compute_stats({5, 1, 3}).median, 3, kTight);
  EXPECT_EQ(compute_stats({}).count, 0u);

  // The same numbers through evaluate: lateral offsets of 1..4 m on a straight run, unaligned.
  const Trajectory gt =
      make_trajectory(4, 1.0, [](std::size_t k, double, double* x, double* y, double* yaw) {
        *x = static_cast<double>(k), *y = 0, *yaw = 0;
      });
  Trajectory est = gt;
  for (std::size_t k = 0; k < 4; ++k) est[k].y = static_cast<double>(k + 1);
  const EvalResult r = evaluate(est, gt);
  EXPECT_NEAR(r.unaligned.ate.rmse, std::sqrt(7.5), kTight);
  EXPECT_NEAR(r.unaligned.ate.stddev, std::sqrt(1.25), kTight);
  EXPECT_NEAR(r.unaligned.ate.max, 4, kTight);
}

TEST(Cdf, QuantilesAndFractions) {
  const ErrorCdf c = compute_cdf({10, 9, 8, 7, 6, 5, 4, 3, 2, 1});
  EXPECT_NEAR(c.quantile(0.7), 7, kTight);
  EXPECT_NEAR(c.quantile(0.5), 5, kTight);
  EXPECT_NEAR(c.quantile(1.0), 10, kTight);
  EXPECT_NEAR(c.quantile(0.05), 1, kTight);
  EXPECT_NEAR(c.fraction_below(7), 0.7, kTight);
  EXPECT_NEAR(c.fraction_below(0.5), 0.0, kTight);
  EXPECT_NEAR(c.fractions.back(), 1.0, kTight);
  EXPECT_EQ(c.errors.front(), 1);
}

TEST(Relative, ScaleDriftIsThePercentEverywhere) {
  // 30 m straight at 0.1 m spacing; the estimate overestimates distance by 1 %.
  const Trajectory gt =
      make_trajectory(301, 10.0, [](std::size_t k, double, double* x, double* y, double* yaw) {
        *x = 0.1 * static_cast<double>(k), *y = 0, *yaw = 0;
      });
  Trajectory est = gt;
  for (StampedPose2& p : est) p.x *= 1.01;
  const RelativeError r = relative_error(associate(est, gt).pairs);
  ASSERT_EQ(r.per_length.size(), 5u);
  const double lengths[] = {1, 2, 5, 10, 20};
  for (std::size_t k = 0; k < 5; ++k) {
    const SegmentError& s = r.per_length[k];
    EXPECT_EQ(s.length_m, lengths[k]);
    EXPECT_EQ(s.count, static_cast<std::size_t>(301 - 10 * lengths[k]));
    EXPECT_NEAR(s.translation_percent_mean, 1.0, 1e-9);
    EXPECT_NEAR(s.translation_percent_max, 1.0, 1e-9);
    EXPECT_NEAR(s.rotation_deg_per_m_mean, 0.0, 1e-12);
  }
  EXPECT_NEAR(r.translation_percent_mean, 1.0, 1e-9);
}

TEST(Relative, HeadingDriftMatchesTheClosedForm) {
  // Ground truth straight; the estimate turns at a constant k rad/m (gyro-like heading drift).
  // Every segment of length L then has the same error: yaw(E) = kL and
  // t(E) = (sin(kL)/k - L, (1 - cos(kL))/k).
  const double k = 0.02;
  const double ds = 0.01;
  const std::size_t n = 2501;  // 25 m
  const Trajectory gt =
      make_trajectory(n, 100.0, [&](std::size_t i, double, double* x, double* y, double* yaw) {
        *x = ds * static_cast<double>(i), *y = 0, *yaw = 0;
      });
  const Trajectory est =
      make_trajectory(n, 100.0, [&](std::size_t i, double, double* x, double* y, double* yaw) {
        const double s = ds * static_cast<double>(i);
        *x = std::sin(k * s) / k, *y = (1 - std::cos(k * s)) / k, *yaw = k * s;
      });
  SegmentOptions opt;
  opt.lengths_m = {1, 5, 20};
  const RelativeError r = relative_error(associate(est, gt).pairs, opt);
  for (const SegmentError& s : r.per_length) {
    const double L = s.length_m;
    const double t_err = std::hypot(std::sin(k * L) / k - L, (1 - std::cos(k * L)) / k);
    EXPECT_NEAR(s.translation_percent_mean, 100 * t_err / L, 1e-6) << L;
    EXPECT_NEAR(s.translation_percent_max, 100 * t_err / L, 1e-6) << L;
    EXPECT_NEAR(s.rotation_deg_per_m_mean, k * 180 / kPi, 1e-6) << L;
    EXPECT_GT(s.count, 0u);
  }
  // Sanity on the closed form: for 20 m at 0.02 rad/m the error is about 20 %.
  EXPECT_NEAR(r.per_length[2].translation_percent_mean, 19.9, 0.1);
}

TEST(Final, LoopClosureErrorAsPercentOfDistance) {
  // Square loop, 40 m; the estimate drifts by (3, 4) m linearly with distance: 5 m at the end.
  const auto loop = [](std::size_t i, double, double* x, double* y, double* yaw) {
    square_point(0.1 * static_cast<double>(i), x, y, yaw);
  };
  const Trajectory gt = make_trajectory(400, 10.0, loop);
  Trajectory closing = gt;
  closing.push_back(StampedPose2::planar(ns(100.0 + 40.0), 0, 0, 0));  // back at the origin
  Trajectory est = closing;
  for (std::size_t i = 0; i < est.size(); ++i) {
    const double f = static_cast<double>(i) / 400.0;
    est[i].x += 3 * f;
    est[i].y += 4 * f;
  }
  const EvalResult r = evaluate(est, closing);
  EXPECT_NEAR(r.distance_m, 40.0, 1e-9);
  EXPECT_NEAR(r.unaligned.final.error_m, 5.0, 1e-9);
  EXPECT_NEAR(r.unaligned.final.percent_of_distance, 12.5, 1e-9);
  EXPECT_NEAR(r.unaligned.ate.max, 5.0, 1e-9);
  EXPECT_LT(r.aligned.ate.rmse, r.unaligned.ate.rmse);  // alignment spreads the drift
}

TEST(Heading, ConstantOffsetIsNotAlignedAwayWhenPositionsAgree) {
  const Trajectory gt =
      make_trajectory(50, 10.0, [](std::size_t k, double, double* x, double* y, double* yaw) {
        *x = 0.1 * static_cast<double>(k), *y = 0.02 * static_cast<double>(k), *yaw = 0.2;
      });
  Trajectory est = gt;
  for (StampedPose2& p : est) p = StampedPose2::planar(p.t_ns, p.x, p.y, p.yaw - 0.1);
  const EvalResult r = evaluate(est, gt);
  EXPECT_NEAR(r.unaligned.heading.mean, 0.1, kTight);
  EXPECT_NEAR(r.aligned.heading.mean, 0.1, kTight);
  EXPECT_NEAR(r.aligned.heading.rmse, 0.1, kTight);
  EXPECT_NEAR(r.unaligned.final.heading_error_rad, -0.1, kTight);
}

// ---- heading increments ----

TEST(HeadingIncrement, ARateErrorGivesTheRateTimesTheInterval) {
  // Truth turns at 0.2 rad/s, the estimate at 0.21 rad/s, both sampled at 50 Hz for 10 s; the
  // estimate also starts 0.3 rad off, which the increment ignores.
  const auto make = [](double rate, double offset) {
    return make_trajectory(501, 50.0, [=](std::size_t, double t, double* x, double* y, double* yaw) {
      *x = t, *y = 0, *yaw = offset + rate * (t - 100.0);
    });
  };
  const Trajectory gt = make(0.2, 0.0), est = make(0.21, 0.3);
  const auto pairs = associate(est, gt).pairs;
  const HeadingIncrementError h = heading_increment_error(pairs, 1.0);
  EXPECT_EQ(h.count, 451u);  // starts 0 .. 9 s, each with a pair 1 s later
  EXPECT_NEAR(h.rms_rad, 0.01, 1e-9);
  EXPECT_NEAR(h.mean_rad, 0.01, 1e-9);
  EXPECT_NEAR(h.max_abs_rad, 0.01, 1e-9);
  const HeadingIncrementError h2 = heading_increment_error(pairs, 2.0);
  EXPECT_NEAR(h2.rms_rad, 0.02, 1e-9);
  EXPECT_EQ(heading_increment_error(pairs, 20.0).count, 0u);  // longer than the run
  EXPECT_EQ(heading_increment_error(pairs, 0.0).count, 0u);
}

TEST(HeadingIncrement, OneBadFrameCountsOnlyInTheIncrementsSpanningIt) {
  // 10 Hz for 10 s, both standing still; the estimate jumps by 0.1 rad at t = 5 s and stays.
  const Trajectory gt = make_trajectory(101, 10.0, [](std::size_t, double, double* x, double* y,
                                                      double* yaw) { *x = *y = *yaw = 0; });
  Trajectory est = gt;
  for (StampedPose2& p : est) {
    if (p.t_ns >= ns(105.0)) p = StampedPose2::planar(p.t_ns, 0, 0, 0.1);
  }
  const HeadingIncrementError h = heading_increment_error(associate(est, gt).pairs, 1.0);
  ASSERT_EQ(h.count, 91u);
  // Starts at 4.0 .. 4.9 s span the jump (t_j = t_i + 1 s is at or past 5 s): 10 of 91.
  EXPECT_NEAR(h.rms_rad, 0.1 * std::sqrt(10.0 / 91.0), 1e-9);
  EXPECT_NEAR(h.max_abs_rad, 0.1, 1e-12);
}

TEST(HeadingIncrement, WrapsAroundPiAndSkipsGaps) {
  // Truth turns through +-pi at 1 rad/s; the estimate matches. A 3 s hole in the estimate: no
  // increment is taken across it.
  const Trajectory gt = make_trajectory(201, 20.0, [](std::size_t, double t, double* x, double* y,
                                                double* yaw) {
    *x = *y = 0;
    *yaw = 2.5 + (t - 100.0);  // wraps at t = 100.64 s
  });
  Trajectory est;
  for (const StampedPose2& p : gt) {
    if (p.t_ns < ns(103.0) || p.t_ns > ns(106.0)) est.push_back(p);
  }
  const HeadingIncrementError h = heading_increment_error(associate(est, gt).pairs, 1.0);
  EXPECT_GT(h.count, 0u);
  EXPECT_LT(h.rms_rad, 1e-9);
  // Pairs before the hole whose 1 s partner lies in it find the next pose more than 1.5 s later.
  std::size_t expected = 0;
  for (std::size_t i = 0; i < est.size(); ++i) {
    for (std::size_t j = i + 1; j < est.size(); ++j) {
      if (est[j].t_ns - est[i].t_ns >= ns(1.0)) {
        if (est[j].t_ns - est[i].t_ns <= ns(1.5)) ++expected;
        break;
      }
    }
  }
  EXPECT_EQ(h.count, expected);
}

// ---- total turn ----

TEST(Turn, TwoFullTurnsReadShortAreUnwrapped) {
  // Truth: two full turns (4 pi) in 20 s at 10 Hz; the estimate reads 90 % of the rate and starts
  // 1 rad off (ignored). Wrapping the end headings would give a few degrees, not 72.
  const auto make = [](double scale, double offset) {
    return make_trajectory(201, 10.0, [=](std::size_t, double t, double* x, double* y,
                                          double* yaw) {
      *x = *y = 0;
      *yaw = offset + scale * (4.0 * M_PI / 20.0) * (t - 100.0);
    });
  };
  const TurnError turn = turn_error(associate(make(0.9, 1.0), make(1.0, 0.0)).pairs);
  EXPECT_NEAR(turn.gt_turn_rad, 4.0 * M_PI, 1e-9);
  EXPECT_NEAR(turn.est_turn_rad, 0.9 * 4.0 * M_PI, 1e-9);
  EXPECT_NEAR(turn.error_rad, -0.4 * M_PI, 1e-9);
  EXPECT_NEAR(turn.percent, -10.0, 1e-9);
}

TEST(Turn, AStraightRunHasNoPercent) {
  // 5 deg of true turn: the error is given, the percentage of so little turn is not.
  const Trajectory gt = make_trajectory(51, 10.0, [](std::size_t, double t, double* x, double* y,
                                                     double* yaw) {
    *x = t - 100.0, *y = 0, *yaw = 0.0872664626 * (t - 100.0) / 5.0;
  });
  Trajectory est = gt;
  for (StampedPose2& p : est) p = StampedPose2::planar(p.t_ns, p.x, p.y, 2.0 * p.yaw);
  const TurnError turn = turn_error(associate(est, gt).pairs);
  EXPECT_NEAR(turn.error_rad, 0.0872664626, 1e-9);
  EXPECT_TRUE(std::isnan(turn.percent));
  EXPECT_EQ(turn_error({}).error_rad, 0.0);
}

TEST(HeadingIncrement, InTheReportJsonAndText) {
  const Trajectory gt =
      make_trajectory(31, 10.0, [](std::size_t, double t, double* x, double* y, double* yaw) {
        *x = t - 100.0, *y = 0, *yaw = 0.1 * (t - 100.0);
      });
  Trajectory est = gt;
  for (StampedPose2& p : est) p = StampedPose2::planar(p.t_ns, p.x, p.y, 1.5 * p.yaw);
  EvalOptions opt;
  opt.heading_intervals_s = {1.0, 2.0};
  const EvalResult r = evaluate(est, gt, opt);
  ASSERT_EQ(r.heading_increments.size(), 2u);
  EXPECT_NEAR(r.heading_increments[0].rms_rad, 0.05, 1e-9);
  EXPECT_NEAR(r.heading_increments[1].rms_rad, 0.1, 1e-9);
  const std::string j = to_json(r);
  EXPECT_NE(j.find("\"heading_increments\": ["), std::string::npos) << j;
  EXPECT_NE(j.find("\"interval_s\": 2"), std::string::npos) << j;
  const std::string t = to_text(r);
  EXPECT_NE(t.find("heading incr. 1 s RMS [deg]"), std::string::npos) << t;
  EXPECT_NE(t.find("2.865"), std::string::npos) << t;  // 0.05 rad
}

// File names are user text: quotes, backslashes, control characters and UTF-8 survive the report.
TEST(Report, JsonEscapesNamesAndReadsBack) {
  const Trajectory gt = make_trajectory(20, 10.0, [](std::size_t k, double, double* x, double* y,
                                                    double* yaw) {
    *x = 0.1 * static_cast<double>(k), *y = 0, *yaw = 0;
  });
  const std::string name = "a\"b\\c\n\t\x01/é.tum";
  const EvalResult r = evaluate(gt, gt, EvalOptions{}, name, "gt.tum");
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_EQ(j["estimate"], name);
  EXPECT_EQ(j["format"], "furrow.eval/1");
  EXPECT_EQ(j["association"]["matched"], 20);
}

TEST(Report, JsonAndTextCarryTheNumbers) {
  const Trajectory gt =
      make_trajectory(4, 1.0, [](std::size_t k, double, double* x, double* y, double* yaw) {
        *x = static_cast<double>(k), *y = 0, *yaw = 0;
      });
  Trajectory est = gt;
  for (std::size_t k = 0; k < 4; ++k) est[k].y = static_cast<double>(k + 1);
  const EvalResult r = evaluate(est, gt, {}, "dir/e\"st.tum", "gt.tum");
  const std::string j = to_json(r);
  EXPECT_NE(j.find("\"estimate\": \"dir/e\\\"st.tum\""), std::string::npos) << j;
  EXPECT_NE(j.find("\"rmse\": 2.7386127875258306"), std::string::npos) << j;
  EXPECT_NE(j.find("\"aligned_se2\": {"), std::string::npos);
  EXPECT_NE(j.find("\"segments\": ["), std::string::npos);
  EXPECT_EQ(nlohmann::json::parse(j)["along_path"]["error_unaligned_m"],
            nlohmann::json::array({1, 2, 3, 4}))
      << j;
  const std::string t = to_text(r);
  EXPECT_NE(t.find("ATE RMSE [m]"), std::string::npos) << t;
  EXPECT_NE(t.find("2.7386"), std::string::npos) << t;
  const std::string csv = to_csv(r);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 5);
}

}  // namespace
}  // namespace furrow::eval
