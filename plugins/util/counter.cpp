// SPDX-License-Identifier: Apache-2.0
// util.counter: a source of Scalar packets at a fixed rate. Emits `count` values
// value_start, value_start + step, ... stamped start_s + i / rate_hz. In live mode it paces
// itself to the stamps (scaled by --realtime).
#include <chrono>
#include <thread>

#include "furrow/msg/plain.hpp"
#include "furrow/plugin.hpp"

namespace furrow::util {

class Counter : public Node {
 public:
  struct Params {
    std::int64_t count = 100;
    double rate_hz = 30.0;
    double start_s = 0.0;
    double value_start = 0.0;
    double step = 1.0;
  };
  static constexpr Output<msg::Scalar> kOut{"out", "the counted value"};
  static void declare(Contract<Params>& c) {
    c.summary("Source of Scalar values at a fixed rate (tests, demos)").source();
    c.output(kOut);
    c.param(&Params::count, "count", "number of packets; 0 = until stopped").min(0);
    c.param(&Params::rate_hz, "rate_hz", "packets per second of stamp time").range(1e-3, 1e7).unit("Hz");
    c.param(&Params::start_s, "start_s", "stamp of the first packet").unit("s");
    c.param(&Params::value_start, "value_start", "first value");
    c.param(&Params::step, "step", "increment between values");
  }
  explicit Counter(const Params& p) : p_(p) {}

  Status open(Context& ctx) override {
    ctx_ = &ctx;
    wall0_ = std::chrono::steady_clock::now();
    return Status::ok();
  }
  Status produce(OutputSet& out) override {
    if (p_.count > 0 && i_ >= p_.count) return Status::end_of_stream();
    if (ctx_->stop_requested()) return Status::end_of_stream();
    const double t = p_.start_s + static_cast<double>(i_) / p_.rate_hz;
    if (ctx_->mode() == RunMode::kLive && ctx_->realtime_factor() > 0) {
      const auto due = wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>((t - p_.start_s) / ctx_->realtime_factor()));
      std::this_thread::sleep_until(due);
    }
    out.emit(kOut, from_seconds(t), msg::Scalar{p_.value_start + p_.step * static_cast<double>(i_)});
    ++i_;
    return Status::ok();
  }

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::int64_t i_ = 0;
  std::chrono::steady_clock::time_point wall0_;
};

}  // namespace furrow::util

FURROW_REGISTER_NODE(furrow::util::Counter, "util.counter")
