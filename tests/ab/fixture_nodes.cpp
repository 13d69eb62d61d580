// SPDX-License-Identifier: Apache-2.0
// Test nodes for tests/ab: a circle trajectory source with seeded noise, and a TUM sink.
//
//   - id: src
//     type: abfix.circle
//     params: {radius: 2, count: 100, rate_hz: 10, noise: 0.05, seed: 1}
//   - id: sink
//     type: abfix.tum_sink
//     params: {path: ${out}/trajectory.tum}
//     inputs: {in: src.out}
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <random>

#include "furrow/messages.hpp"
#include "furrow/plugin.hpp"

namespace furrow::abfix {

// Pose on a circle of `radius` centred at (0, radius), starting at the origin heading +x, at
// angular rate speed_mps / radius; every pose gets N(0, noise^2) added to x and y.
class Circle : public Node {
 public:
  struct Params {
    double radius = 2.0;
    std::int64_t count = 100;
    double rate_hz = 10.0;
    double speed_mps = 0.5;
    double noise = 0.0;
    std::int64_t seed = 1;
  };
  static constexpr Output<msg::Pose2D> kOut{"out", "pose on the circle, with noise"};
  static void declare(Contract<Params>& c) {
    c.summary("Circle trajectory with seeded Gaussian position noise (furrow ab tests)").source();
    c.output(kOut);
    c.param(&Params::radius, "radius", "circle radius").range(0.01, 1e4).unit("m");
    c.param(&Params::count, "count", "poses").range(1, 1000000);
    c.param(&Params::rate_hz, "rate_hz", "poses per second").range(0.01, 1e6).unit("Hz");
    c.param(&Params::speed_mps, "speed_mps", "speed along the circle").unit("m/s");
    c.param(&Params::noise, "noise", "position noise standard deviation").min(0).unit("m");
    c.param(&Params::seed, "seed", "noise seed");
  }
  explicit Circle(const Params& p) : p_(p), rng_(static_cast<std::uint64_t>(p.seed)) {}
  Status produce(OutputSet& out) override {
    if (i_ >= p_.count) return Status::end_of_stream();
    const double t = static_cast<double>(i_) / p_.rate_hz;
    const double a = p_.speed_mps * t / p_.radius;
    std::normal_distribution<double> n(0.0, 1.0);
    msg::Pose2D pose;
    pose.x = p_.radius * std::sin(a) + p_.noise * n(rng_);
    pose.y = p_.radius * (1 - std::cos(a)) + p_.noise * n(rng_);
    pose.theta = a;
    out.emit(kOut, from_seconds(t), pose);
    ++i_;
    return Status::ok();
  }

 private:
  Params p_;
  std::mt19937_64 rng_;
  std::int64_t i_ = 0;
};

// Writes Pose2D packets as TUM lines (t x y z qx qy qz qw).
class TumSink : public Node {
 public:
  struct Params {
    std::string path;
  };
  static constexpr Input<msg::Pose2D> kIn{"in", "poses"};
  static void declare(Contract<Params>& c) {
    c.summary("Writes poses to a TUM file (furrow ab tests)");
    c.input(kIn);
    c.param(&Params::path, "path", "output file").required();
  }
  explicit TumSink(const Params& p) : p_(p) {}
  Status open(Context&) override {
    const std::filesystem::path path(p_.path);
    std::error_code ec;
    if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path(), ec);
    file_.open(path);
    if (!file_) return Status::error("cannot write '" + p_.path + "'");
    file_ << std::setprecision(17);
    return Status::ok();
  }
  Status process(const InputSet& in, OutputSet&) override {
    const msg::Pose2D& p = *in.get(kIn);
    file_ << to_seconds(in.stamp()) << " " << p.x << " " << p.y << " 0 0 0 "
          << std::sin(p.theta / 2) << " " << std::cos(p.theta / 2) << "\n";
    return file_ ? Status::ok() : Status::error("write failed");
  }
  Status close(Context&) override {
    file_.close();
    return Status::ok();
  }

 private:
  Params p_;
  std::ofstream file_;
};

}  // namespace furrow::abfix

FURROW_REGISTER_NODE(furrow::abfix::Circle, "abfix.circle")
FURROW_REGISTER_NODE(furrow::abfix::TumSink, "abfix.tum_sink")
FURROW_PLUGIN("ab_fixture")
