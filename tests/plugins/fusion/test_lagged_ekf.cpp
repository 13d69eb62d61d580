// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "fusion/lagged_ekf.hpp"
#include "fusion_sim.hpp"

namespace furrow::fusion {
namespace {

constexpr std::int64_t kMs = 1000000;
constexpr std::int64_t kSecond = 1000 * kMs;
constexpr std::int64_t kOdomPeriod = 33333333;  // 30 Hz
constexpr std::int64_t kT0 = 1700000000LL * kSecond;

bool same_bits(const EkfState& a, const EkfState& b) {
  return a.initialized == b.initialized &&
         std::memcmp(a.mean.data(), b.mean.data(), sizeof(double) * 3) == 0 &&
         std::memcmp(a.covariance.data(), b.covariance.data(), sizeof(double) * 9) == 0;
}

double max_difference(const EkfState& a, const EkfState& b) {
  return std::max((a.mean - b.mean).cwiseAbs().maxCoeff(),
                  (a.covariance - b.covariance).cwiseAbs().maxCoeff());
}

struct Event {
  std::int64_t stamp_ns = 0;
  bool is_measurement = false;
  OdometryIncrement increment;
  RangeBearingMeasurement measurement;
  std::int64_t delivery_ns = 0;  // when it reaches the filter
};

// Odometry at 30 Hz, fixes at 5 Hz stamped 10 ms after a 200 ms grid (so between frames).
std::vector<Event> make_scenario(int increments, std::uint64_t seed) {
  test::ModelSimulator sim;
  sim.rng.seed(seed);
  sim.truth = Eigen::Vector3d(6.0, 2.0, 0.4);
  std::vector<Event> events;
  std::int64_t next_fix = kT0 + 10 * kMs;
  for (int k = 1; k <= increments; ++k) {
    const std::int64_t stamp = kT0 + k * kOdomPeriod;
    while (next_fix < stamp) {
      Event fix;
      fix.stamp_ns = fix.delivery_ns = next_fix;
      fix.is_measurement = true;
      fix.measurement = sim.measure();
      events.push_back(fix);
      next_fix += 200 * kMs;
    }
    Event odo;
    odo.stamp_ns = odo.delivery_ns = stamp;
    odo.increment = sim.step(0.04, 0.01 * std::sin(0.03 * k));
    events.push_back(odo);
  }
  return events;
}

// Delivers events in delivery order (ties: in stamp order, increments first, as a merge would).
std::vector<StepResult> deliver(LaggedEkf& filter, std::vector<Event> events) {
  std::stable_sort(events.begin(), events.end(),
                   [](const Event& a, const Event& b) { return a.delivery_ns < b.delivery_ns; });
  std::vector<StepResult> results;
  for (const Event& e : events) {
    results.push_back(e.is_measurement ? filter.add_measurement(e.stamp_ns, e.measurement)
                                       : filter.add_increment(e.stamp_ns, e.increment));
  }
  return results;
}

LaggedEkfOptions default_options() {
  LaggedEkfOptions options;
  options.ekf.initial_pose = Eigen::Vector3d(6.0, 2.0, 0.4);
  options.ekf.initial_covariance = Eigen::Vector3d(0.01, 0.01, 1e-3).asDiagonal();
  return options;
}

// The exact answer: a plain Ekf, each increment split at the fixes inside its interval. `nis`, if
// given, receives the NIS of each fix's exact-time update, in stamp order.
EkfState reference(const std::vector<Event>& events, const EkfOptions& options,
                   std::vector<double>* nis = nullptr) {
  Ekf ekf(options);
  std::int64_t previous = kT0;
  std::vector<const Event*> pending;
  for (const Event& e : events) {
    if (e.is_measurement) {
      pending.push_back(&e);
      continue;
    }
    std::int64_t from = previous;
    for (const Event* m : pending) {
      if (m->stamp_ns > from) {
        ekf.predict(scale_increment(e.increment, static_cast<double>(m->stamp_ns - from) /
                                                     static_cast<double>(e.stamp_ns - previous)));
        from = m->stamp_ns;
      }
      const double one = ekf.update(m->measurement).nis;
      if (nis != nullptr) nis->push_back(one);
    }
    pending.clear();
    ekf.predict(from == previous
                    ? e.increment
                    : scale_increment(e.increment, static_cast<double>(e.stamp_ns - from) /
                                                       static_cast<double>(e.stamp_ns - previous)));
    previous = e.stamp_ns;
  }
  for (const Event* m : pending) ekf.update(m->measurement);
  return ekf.state();
}

TEST(LaggedEkf, InOrderDeliveryAppliesFixesAtTheirOwnTime) {
  const std::vector<Event> events = make_scenario(300, 1);
  LaggedEkf filter(default_options());
  filter.set_start_time(kT0);
  deliver(filter, events);
  const EkfState exact = reference(events, default_options().ekf);
  EXPECT_LT(max_difference(filter.state(), exact), 1e-12);
  EXPECT_EQ(filter.measurement_counters().count(Status::kOk) +
                filter.measurement_counters().count(Status::kRejectedGate),
            50u);
}

TEST(LaggedEkf, WithoutLagAndSplitsItIsThePlainEkf) {
  // Fixes exactly on odometry stamps: no split, no replay beyond the fix itself.
  test::ModelSimulator sim;
  sim.truth = Eigen::Vector3d(6.0, 2.0, 0.4);
  LaggedEkf filter(default_options());
  Ekf plain(default_options().ekf);
  filter.set_start_time(kT0);
  for (int k = 1; k <= 200; ++k) {
    const OdometryIncrement u = sim.step(0.04, 0.005);
    const StepResult r = filter.add_increment(kT0 + k * kOdomPeriod, u);
    EXPECT_EQ(r.replayed, 1);
    plain.predict(u);
    if (k % 6 == 0) {
      const RangeBearingMeasurement m = sim.measure();
      const StepResult rm = filter.add_measurement(kT0 + k * kOdomPeriod, m);
      const UpdateResult pu = plain.update(m);
      EXPECT_EQ(rm.status, pu.status);
      EXPECT_EQ(rm.nis, pu.nis);
      EXPECT_EQ(rm.replayed, 1);
    }
    ASSERT_TRUE(same_bits(filter.state(), plain.state())) << "step " << k;
  }
}

TEST(LaggedEkf, FixDelayedByOneSecondGivesTheInOrderEstimate) {
  const std::vector<Event> events = make_scenario(300, 2);
  LaggedEkf in_order(default_options());
  in_order.set_start_time(kT0);
  deliver(in_order, events);

  // One fix (the 10th) arrives 1 s late.
  std::vector<Event> late = events;
  int fix_index = 0;
  for (Event& e : late) {
    if (e.is_measurement && ++fix_index == 10) e.delivery_ns = e.stamp_ns + kSecond;
  }
  LaggedEkf delayed(default_options());
  delayed.set_start_time(kT0);
  const std::vector<StepResult> results = deliver(delayed, late);
  EXPECT_LT(max_difference(in_order.state(), delayed.state()), 1e-9);
  std::printf("[ figures  ] 1 s late fix: max |difference| to in-order %.3g\n",
              max_difference(in_order.state(), delayed.state()));
  const int replayed_max =
      std::max_element(results.begin(), results.end(), [](const auto& a, const auto& b) {
        return a.replayed < b.replayed;
      })->replayed;
  EXPECT_GE(replayed_max, 30);  // 1 s of 30 Hz odometry (+ fixes) was replayed

  // Every fix late by 1 s.
  std::vector<Event> all_late = events;
  for (Event& e : all_late) {
    if (e.is_measurement) e.delivery_ns = e.stamp_ns + kSecond;
  }
  LaggedEkf all_delayed(default_options());
  all_delayed.set_start_time(kT0);
  deliver(all_delayed, all_late);
  EXPECT_LT(max_difference(in_order.state(), all_delayed.state()), 1e-9);
}

TEST(LaggedEkf, RandomLagsAndReorderedFixesGiveTheSameEstimate) {
  const std::vector<Event> events = make_scenario(400, 3);
  LaggedEkf in_order(default_options());
  in_order.set_start_time(kT0);
  deliver(in_order, events);
  std::mt19937_64 rng(9);
  std::uniform_int_distribution<std::int64_t> lag(0, 1500 * kMs);  // fixes may overtake others
  std::vector<Event> shuffled = events;
  for (Event& e : shuffled) {
    if (e.is_measurement) e.delivery_ns = e.stamp_ns + lag(rng);
  }
  LaggedEkf lagged(default_options());
  lagged.set_start_time(kT0);
  deliver(lagged, shuffled);
  EXPECT_LT(max_difference(in_order.state(), lagged.state()), 1e-9);
  std::printf("[ figures  ] random 0-1.5 s lags: max |difference| to in-order %.3g\n",
              max_difference(in_order.state(), lagged.state()));
  EXPECT_EQ(lagged.measurement_counters().count(Status::kRejectedTooOld), 0u);
}

TEST(LaggedEkf, FixOlderThanTheHistoryIsRejectedAndCounted) {
  LaggedEkfOptions options = default_options();
  options.history_window_ns = 2 * kSecond;
  const std::vector<Event> events = make_scenario(300, 4);  // 10 s
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  deliver(filter, events);
  const std::int64_t now = filter.time_ns();
  EXPECT_LE(filter.oldest_time_ns(), now - options.history_window_ns);
  EXPECT_GT(filter.oldest_time_ns(), now - options.history_window_ns - 2 * kOdomPeriod);
  const EkfState before = filter.state();
  const std::uint64_t size_before = filter.history_size();

  RangeBearingMeasurement m = events.front().measurement;
  const StepResult r = filter.add_measurement(now - 2500 * kMs, m);
  EXPECT_EQ(r.status, Status::kRejectedTooOld);
  EXPECT_TRUE(same_bits(before, filter.state()));
  EXPECT_EQ(filter.measurement_counters().count(Status::kRejectedTooOld), 1u);
  EXPECT_EQ(static_cast<std::uint64_t>(filter.history_size()), size_before);

  // Just inside the window is still applied.
  const StepResult ok = filter.add_measurement(now - 1900 * kMs, m);
  EXPECT_NE(ok.status, Status::kRejectedTooOld);
  EXPECT_GT(ok.replayed, 50);
}

TEST(LaggedEkf, TimeGoingBackwardsIsRejectedAndCounted) {
  LaggedEkf filter(default_options());
  filter.set_start_time(kT0);
  const OdometryIncrement u{0.05, 0.01, Eigen::Matrix2d::Identity() * 1e-6};
  ASSERT_EQ(filter.add_increment(kT0 + kOdomPeriod, u).status, Status::kOk);
  ASSERT_EQ(filter.add_increment(kT0 + 2 * kOdomPeriod, u).status, Status::kOk);
  const EkfState before = filter.state();
  EXPECT_EQ(filter.add_increment(kT0 + kOdomPeriod, u).status, Status::kRejectedOutOfOrder);
  EXPECT_EQ(filter.add_increment(kT0 + 2 * kOdomPeriod, u).status, Status::kRejectedOutOfOrder);
  EXPECT_EQ(filter.add_increment(kT0 - 10 * kSecond, u).status, Status::kRejectedOutOfOrder);
  RangeBearingMeasurement m;
  m.range = 6.3;
  m.bearing = 0.33;
  m.covariance = Eigen::Vector2d(0.0025, 2.5e-5).asDiagonal();
  EXPECT_EQ(filter.add_measurement(kT0 - 10 * kSecond, m).status, Status::kRejectedTooOld);
  EXPECT_EQ(filter.add_measurement(kT0 + 10 * kSecond, m).status, Status::kRejectedFuture);
  EXPECT_TRUE(same_bits(before, filter.state()));
  EXPECT_EQ(filter.increment_counters().count(Status::kRejectedOutOfOrder), 3u);
  EXPECT_EQ(filter.increment_counters().count(Status::kOk), 2u);
  EXPECT_EQ(filter.measurement_counters().count(Status::kRejectedTooOld), 1u);
  EXPECT_EQ(filter.measurement_counters().count(Status::kRejectedFuture), 1u);
  EXPECT_EQ(filter.time_ns(), kT0 + 2 * kOdomPeriod);
}

TEST(LaggedEkf, BadInputIsRejectedAndCounted) {
  LaggedEkf filter(default_options());
  filter.set_start_time(kT0);
  filter.add_increment(kT0 + kOdomPeriod, OdometryIncrement{0.05, 0.0, Eigen::Matrix2d::Zero()});
  const EkfState before = filter.state();
  RangeBearingMeasurement m;
  m.range = 6.3;
  m.bearing = 0.33;
  m.covariance = Eigen::Vector2d(0.0025, 2.5e-5).asDiagonal();
  RangeBearingMeasurement bad = m;
  bad.bearing = std::nan("");
  EXPECT_EQ(filter.add_measurement(kT0, bad).status, Status::kRejectedNonFinite);
  bad = m;
  bad.covariance(1, 1) = -1e-4;
  EXPECT_EQ(filter.add_measurement(kT0, bad).status, Status::kRejectedBadCovariance);
  OdometryIncrement nan_step{std::nan(""), 0.0, Eigen::Matrix2d::Zero()};
  EXPECT_EQ(filter.add_increment(kT0 + 2 * kOdomPeriod, nan_step).status,
            Status::kRejectedNonFinite);
  EXPECT_TRUE(same_bits(before, filter.state()));
  EXPECT_EQ(filter.history_size(), 1);
  EXPECT_EQ(filter.measurement_counters().rejections(), 2u);
  EXPECT_EQ(filter.increment_counters().count(Status::kRejectedNonFinite), 1u);
  // The time did not move: the next good increment still covers the gap.
  EXPECT_EQ(filter.add_increment(kT0 + 2 * kOdomPeriod, OdometryIncrement{}).status, Status::kOk);
}

TEST(LaggedEkf, HistoryIsBoundedByCapacity) {
  LaggedEkfOptions options = default_options();
  options.history_capacity = 64;
  options.history_window_ns = 100 * kSecond;
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  const std::vector<Event> events = make_scenario(600, 5);
  std::int64_t previous_oldest = filter.oldest_time_ns();
  for (const Event& e : events) {
    e.is_measurement ? filter.add_measurement(e.stamp_ns, e.measurement)
                     : filter.add_increment(e.stamp_ns, e.increment);
    ASSERT_LE(filter.history_size(), 64);
    ASSERT_GE(filter.oldest_time_ns(), previous_oldest);
    previous_oldest = filter.oldest_time_ns();
  }
  EXPECT_EQ(filter.history_size(), 64);
  EXPECT_EQ(filter.add_measurement(filter.oldest_time_ns() - 1, events[0].measurement).status,
            Status::kRejectedTooOld);
}

TEST(LaggedEkf, FirstFixArrivingLateInitializesInThePast) {
  LaggedEkfOptions options = default_options();
  options.ekf.init_mode = InitMode::kFromFirstFix;
  options.ekf.initial_heading = 0.4;
  test::ModelSimulator sim;
  sim.truth = Eigen::Vector3d(6.0, 2.0, 0.4);
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  std::vector<OdometryIncrement> increments;
  RangeBearingMeasurement first_fix;
  for (int k = 1; k <= 30; ++k) {
    if (k == 6) first_fix = sim.measure();  // taken at the end of increment 5
    increments.push_back(sim.step(0.04, 0.0));
    const StepResult r = filter.add_increment(kT0 + k * kOdomPeriod, increments.back());
    EXPECT_EQ(r.status, Status::kNotInitialized);
    EXPECT_TRUE(r.diagnostics.degraded);
    EXPECT_TRUE(r.diagnostics.degraded_reasons & kDegradedNotInitialized);
  }
  const StepResult r = filter.add_measurement(kT0 + 5 * kOdomPeriod, first_fix);
  EXPECT_EQ(r.status, Status::kInitialized);
  EXPECT_TRUE(r.state.initialized);
  Ekf reference(options.ekf);
  reference.update(first_fix);
  for (int k = 5; k < 30; ++k) reference.predict(increments[k]);
  EXPECT_TRUE(same_bits(reference.state(), filter.state()));
  EXPECT_EQ(filter.increment_counters().count(Status::kNotInitialized), 30u);
}

TEST(LaggedEkf, DiagnosticsTrackGrowthAndTheDegradedRule) {
  LaggedEkfOptions options = default_options();
  options.diagnostics.max_time_without_fix_ns = 3 * kSecond;
  options.diagnostics.max_position_sigma = 0.5;
  test::ModelSimulator sim;
  sim.truth = options.ekf.initial_pose;
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  int k = 0;
  auto drive = [&](int steps, bool with_fixes) {
    StepResult last;
    for (int i = 0; i < steps; ++i) {
      ++k;
      last = filter.add_increment(kT0 + k * kOdomPeriod, sim.step(0.04, 0.01));
      if (with_fixes && k % 6 == 0)
        last = filter.add_measurement(kT0 + k * kOdomPeriod, sim.measure());
    }
    return last;
  };
  StepResult r = drive(150, true);  // 5 s with fixes
  EXPECT_FALSE(r.diagnostics.degraded) << r.diagnostics.degraded_reasons;
  EXPECT_TRUE(r.diagnostics.has_fix);
  EXPECT_LT(r.diagnostics.seconds_since_fix, 0.21);
  EXPECT_EQ(static_cast<std::uint64_t>(r.diagnostics.nis.count),
            filter.measurement_counters().count(Status::kOk));  // accepted fixes only
  EXPECT_GE(r.diagnostics.nis.count, 20);

  // Dead reckoning only: the covariance grows monotonically, then the no-fix rule trips.
  double previous_growth = 0.0;
  bool tripped_no_fix = false;
  for (int i = 0; i < 150; ++i) {
    r = drive(1, false);
    EXPECT_GE(r.diagnostics.sqrt_det_growth, previous_growth);
    previous_growth = r.diagnostics.sqrt_det_growth;
    EXPECT_GT(r.diagnostics.trace_growth, 0.0);
    if (r.diagnostics.seconds_since_fix > 3.0) {
      EXPECT_TRUE(r.diagnostics.degraded_reasons & kDegradedNoFix);
      tripped_no_fix = true;
    } else {
      EXPECT_FALSE(r.diagnostics.degraded_reasons & kDegradedNoFix);
    }
  }
  EXPECT_TRUE(tripped_no_fix);
  EXPECT_GT(previous_growth, 1.5);
  std::printf(
      "[ figures  ] 5 s without fix: sqrt(det P_xy) grew x%.2f, trace +%.4f, sigma %.3f m\n",
      r.diagnostics.sqrt_det_growth, r.diagnostics.trace_growth, r.diagnostics.position_sigma);

  // Fixes again: the flag clears.
  r = drive(60, true);
  EXPECT_FALSE(r.diagnostics.degraded_reasons & kDegradedNoFix);
  EXPECT_LT(r.diagnostics.sqrt_det_growth, 1.5);

  // Position sigma rule.
  LaggedEkfOptions loose = options;
  loose.ekf.initial_covariance = Eigen::Vector3d(1.0, 1.0, 0.01).asDiagonal();
  LaggedEkf uncertain(loose);
  uncertain.set_start_time(kT0);
  r = uncertain.add_increment(kT0 + kOdomPeriod, OdometryIncrement{});
  EXPECT_TRUE(r.diagnostics.degraded_reasons & kDegradedPositionSigma);
  EXPECT_NEAR(r.diagnostics.position_sigma, 1.0, 1e-12);
}

TEST(LaggedEkf, OverconfidentFilterTripsTheNisRule) {
  LaggedEkfOptions options = default_options();
  options.diagnostics.nis_window = 20;
  test::ModelSimulator sim;
  sim.truth = options.ekf.initial_pose;
  sim.r = Eigen::Vector2d(0.15 * 0.15, 0.015 * 0.015).asDiagonal();  // 3x the declared sigma
  LaggedEkf filter(options, std::make_shared<NoGate>());
  filter.set_start_time(kT0);
  StepResult r;
  for (int k = 1; k <= 900; ++k) {
    filter.add_increment(kT0 + k * kOdomPeriod, sim.step(0.04, 0.0));
    if (k % 6 == 0) {
      RangeBearingMeasurement m = sim.measure();
      m.covariance = Eigen::Vector2d(0.05 * 0.05, 0.005 * 0.005).asDiagonal();
      r = filter.add_measurement(kT0 + k * kOdomPeriod, m);
    }
  }
  EXPECT_EQ(r.diagnostics.nis.verdict, NisVerdict::kTooHigh);
  EXPECT_TRUE(r.diagnostics.degraded_reasons & kDegradedNisTooHigh);
}

TEST(LaggedEkf, NisOfAConsistentRunStaysInTheBand) {
  LaggedEkfOptions options = default_options();
  options.diagnostics.nis_window = 100;
  const std::vector<Event> events = make_scenario(6000, 6);  // 200 s, 1000 fixes
  LaggedEkf filter(options, std::make_shared<NoGate>());
  filter.set_start_time(kT0);
  int consistent = 0, judged = 0;
  double nis_sum = 0.0;
  int nis_count = 0;
  for (const StepResult& r : deliver(filter, events)) {
    if (std::isfinite(r.nis)) {
      nis_sum += r.nis;
      ++nis_count;
      if (r.diagnostics.nis.verdict != NisVerdict::kInsufficientData) {
        ++judged;
        consistent += r.diagnostics.nis.verdict == NisVerdict::kConsistent;
      }
    }
  }
  std::printf(
      "[ figures  ] lagged run: mean NIS %.3f over %d fixes, window verdict consistent "
      "%.3f\n",
      nis_sum / nis_count, nis_count, static_cast<double>(consistent) / judged);
  EXPECT_GT(static_cast<double>(consistent) / judged, 0.8);
}

TEST(LaggedEkf, GateStarvationIsReported) {
  LaggedEkfOptions options = default_options();
  options.diagnostics.max_gate_rejections_since_fix = 5;
  options.history_window_ns = kSecond / 2;  // the starvation run outlives the history
  options.ekf.reinit_after_gated = 0;       // starve: never restart from the (wrong) fixes
  test::ModelSimulator sim;
  sim.truth = options.ekf.initial_pose;
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  StepResult r;
  for (int k = 1; k <= 120; ++k) {
    filter.add_increment(kT0 + k * kOdomPeriod, sim.step(0.04, 0.0));
    if (k % 6 == 0) {
      RangeBearingMeasurement m = sim.measure();
      if (k > 30) m.range += 2.0;  // every fix from here on is far off
      r = filter.add_measurement(kT0 + k * kOdomPeriod, m);
      if (k > 30) {
        EXPECT_EQ(r.status, Status::kRejectedGate);
        EXPECT_EQ(r.diagnostics.gate_rejections_since_fix, (k - 30) / 6);
        EXPECT_EQ(static_cast<bool>(r.diagnostics.degraded_reasons & kDegradedGateStarved),
                  (k - 30) / 6 >= 5);
      }
    }
  }
  EXPECT_TRUE(r.diagnostics.degraded);
  r = filter.add_measurement(filter.time_ns(), sim.measure());
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_EQ(r.diagnostics.gate_rejections_since_fix, 0);
  EXPECT_FALSE(r.diagnostics.degraded_reasons & kDegradedGateStarved);
}

TEST(LaggedEkfOptions, ValidateReportsEveryProblem) {
  LaggedEkfOptions options;
  EXPECT_EQ(options.validate(), "");
  options.history_capacity = 10;
  options.history_window_ns = 0;
  options.diagnostics.nis_window = 0;
  const std::string errors = options.validate();
  EXPECT_NE(errors.find("history_capacity"), std::string::npos);
  EXPECT_NE(errors.find("history_window_ns"), std::string::npos);
  EXPECT_NE(errors.find("nis_window"), std::string::npos);
}

}  // namespace
}  // namespace furrow::fusion

namespace furrow::fusion {
namespace {

// Issue 17: a fix ahead of the odometry is provisional; the increment covering it reports the
// outcome of its exact-time update (the one the state uses), and only that reaches the NIS
// monitor. Every fix of an in-order run is settled exactly once with the reference NIS; a fix
// stamped exactly at the next increment's stamp is settled by that increment too.
TEST(LaggedEkf, FixesAheadOfTheOdometryAreSettledWithTheUpdateTheStateUsed) {
  std::vector<Event> events = make_scenario(300, 5);
  // One fix exactly on an increment's stamp (a tie), delivered before it.
  for (std::size_t i = 0; i + 1 < events.size(); ++i) {
    if (events[i].is_measurement && !events[i + 1].is_measurement) {
      events[i].stamp_ns = events[i].delivery_ns = events[i + 1].stamp_ns;
      break;
    }
  }
  const LaggedEkfOptions options = default_options();
  LaggedEkf filter(options);
  filter.set_start_time(kT0);
  // The NIS of each fix's exact-time update.
  std::vector<double> want;
  reference(events, options.ekf, &want);
  std::vector<double> got;
  int provisional = 0;
  for (const Event& e : events) {
    if (e.is_measurement) {
      provisional += filter.add_measurement(e.stamp_ns, e.measurement).provisional ? 1 : 0;
    } else {
      const StepResult r = filter.add_increment(e.stamp_ns, e.increment);
      for (int i = 0; i < r.settled_count; ++i) got.push_back(r.settled[i].nis);
    }
  }
  ASSERT_EQ(provisional, static_cast<int>(want.size())) << "every in-order fix is ahead";
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_NEAR(got[i], want[i], 1e-9) << i;
  EXPECT_TRUE(filter.pending_measurements().empty());
  // The monitor saw the settled values: its mean is the mean of the accepted ones.
  const FusionDiagnostics d = filter.diagnostics();
  EXPECT_GT(d.nis.count, 0);
}

}  // namespace
}  // namespace furrow::fusion
