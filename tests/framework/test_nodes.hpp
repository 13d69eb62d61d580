// SPDX-License-Identifier: Apache-2.0
#pragma once
// Node types defined in the test binaries (registered in-process with NodeRegistry::add), and a
// process-wide store where they record what they saw. Each test uses its own store keys.
//
//   t.source   Scalar source: `count` packets (0 = until stopped) at `rate_hz`, paced in live mode
//   t.record   sink with inputs a (required) and b (optional): records stamp, value and port
//   t.accum    stateful: out = running sum of inputs (order-dependent on purpose)
//   t.fail     forwards, then throws (mode: throw) or returns Status::error (mode: error) at call `at`
//   t.slow     forwards after `duration_s`; records how many source packets were in flight
//   t.params   parameters of every kind (for validator and harness tests)
//   t.pose     sink taking a Pose2D (port type mismatch tests)
//   t.pair     two inputs, records each call (input policy tests in the harness)
//   t.overtake reentrant pass-through whose call for value 0 waits until a later call has run
//              (forces later packets to finish first; guarded, never blocks for good)
//   t.gate     pass-through that blocks until the store counter `<key>.open` is set
//   t.degrade  forwards; reports Context::degraded(reason) on every `every`-th call from `from`
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "furrow/messages.hpp"
#include "furrow/node.hpp"
#include "furrow/registry.hpp"

namespace furrow::test {

struct Record {
  Timestamp stamp = 0;
  double value = 0.0;
  int port = 0;  // 0 = a, 1 = b, 2 = a and b in the same call
  bool operator==(const Record& o) const {
    return stamp == o.stamp && value == o.value && port == o.port;
  }
};

class Store {
 public:
  static Store& get() {
    static Store s;
    return s;
  }
  void clear() {
    std::lock_guard<std::mutex> lock(mu_);
    records_.clear();
    events_.clear();
    counters_.clear();
  }
  void record(const std::string& key, Record r) {
    std::lock_guard<std::mutex> lock(mu_);
    records_[key].push_back(r);
  }
  std::vector<Record> records(const std::string& key) {
    std::lock_guard<std::mutex> lock(mu_);
    return records_[key];
  }
  void event(const std::string& key, const std::string& what) {
    std::lock_guard<std::mutex> lock(mu_);
    events_[key].push_back(what);
  }
  std::vector<std::string> events(const std::string& key) {
    std::lock_guard<std::mutex> lock(mu_);
    return events_[key];
  }
  std::atomic<std::int64_t>& counter(const std::string& key) {
    std::lock_guard<std::mutex> lock(mu_);
    return counters_[key];
  }

 private:
  std::mutex mu_;
  std::map<std::string, std::vector<Record>> records_;
  std::map<std::string, std::vector<std::string>> events_;
  std::map<std::string, std::atomic<std::int64_t>> counters_;
};

// Records open/close of a node under its key.
class Probed : public Node {
 public:
  explicit Probed(std::string key) : key_(std::move(key)) {}
  Status open(Context& ctx) override {
    ctx_ = &ctx;
    Store::get().event(key_, "open");
    return Status::ok();
  }
  Status close(Context&) override {
    Store::get().event(key_, "close");
    return Status::ok();
  }

 protected:
  std::string key_;
  Context* ctx_ = nullptr;
};

class TestSource : public Probed {
 public:
  struct Params {
    std::int64_t count = 10;
    double rate_hz = 10.0;
    double start_s = 0.0;
    std::string key = "source";
  };
  static constexpr Output<msg::Scalar> kOut{"out", "0, 1, 2, ..."};
  static void declare(Contract<Params>& c) {
    c.summary("test source").source();
    c.output(kOut);
    c.param(&Params::count, "count", "packets, 0 = until stopped").min(0);
    c.param(&Params::rate_hz, "rate_hz", "rate").range(1e-3, 1e7).unit("Hz");
    c.param(&Params::start_s, "start_s", "first stamp").unit("s");
    c.param(&Params::key, "key", "store key");
  }
  explicit TestSource(const Params& p) : Probed(p.key), p_(p) {}
  Status open(Context& ctx) override {
    wall0_ = std::chrono::steady_clock::now();
    return Probed::open(ctx);
  }
  Status produce(OutputSet& out) override {
    if (p_.count > 0 && i_ >= p_.count) return Status::end_of_stream();
    if (ctx_->stop_requested()) return Status::end_of_stream();
    const double t = static_cast<double>(i_) / p_.rate_hz;
    if (ctx_->mode() == RunMode::kLive && ctx_->realtime_factor() > 0) {
      std::this_thread::sleep_until(
          wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(t / ctx_->realtime_factor())));
    }
    out.emit(kOut, from_seconds(p_.start_s + t), msg::Scalar{static_cast<double>(i_)});
    ++i_;
    Store::get().counter(key_ + ".emitted")++;
    return Status::ok();
  }

 private:
  Params p_;
  std::int64_t i_ = 0;
  std::chrono::steady_clock::time_point wall0_;
};

class Recorder : public Probed {
 public:
  struct Params {
    std::string key = "record";
  };
  static constexpr Input<msg::Scalar> kA{"a", "first"};
  static constexpr Input<msg::Scalar> kB{"b", "second", true};
  static void declare(Contract<Params>& c) {
    c.summary("test sink");
    c.input(kA);
    c.input(kB);
    c.param(&Params::key, "key", "store key");
  }
  explicit Recorder(const Params& p) : Probed(p.key) {}
  Status process(const InputSet& in, OutputSet&) override {
    const msg::Scalar* a = in.get(kA);
    const msg::Scalar* b = in.get(kB);
    Record r;
    r.stamp = in.stamp();
    r.port = a && b ? 2 : (a ? 0 : 1);
    r.value = (a ? a->value : 0.0) + (b ? b->value : 0.0);
    Store::get().record(key_, r);
    return Status::ok();
  }
};

class Accumulator : public Node {
 public:
  struct Params {
    double decay = 0.5;
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "decayed running sum"};
  static void declare(Contract<Params>& c) {
    c.summary("stateful test node");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::decay, "decay", "factor on the previous sum").range(0, 1);
  }
  explicit Accumulator(const Params& p) : p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    sum_ = p_.decay * sum_ + in.get(kIn)->value + 1e-3 * static_cast<double>(calls_++);
    out.emit(kOut, in.stamp(), msg::Scalar{sum_});
    return Status::ok();
  }

 private:
  Params p_;
  double sum_ = 0.0;
  std::int64_t calls_ = 0;
};

class Fail : public Probed {
 public:
  struct Params {
    std::int64_t at = 5;
    std::string mode = "throw";
    std::string key = "fail";
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet, until `at`"};
  static void declare(Contract<Params>& c) {
    c.summary("fails at call `at`");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::at, "at", "0-based call that fails").min(0);
    c.param(&Params::mode, "mode", "how it fails").choices({"throw", "error"});
    c.param(&Params::key, "key", "store key");
  }
  explicit Fail(const Params& p) : Probed(p.key), p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    if (calls_++ == p_.at) {
      if (p_.mode == "throw") throw std::runtime_error("test failure on purpose");
      return Status::error("bad packet on purpose");
    }
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }

 private:
  Params p_;
  std::int64_t calls_ = 0;
};

// Slow consumer: for each packet, how many packets the source `source_key` has emitted that this
// node has not yet consumed (what sits in queues between them).
class Slow : public Probed {
 public:
  struct Params {
    double duration_s = 0.002;
    std::string source_key = "source";
    std::string key = "slow";
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet, later"};
  static void declare(Contract<Params>& c) {
    c.summary("slow test node");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::duration_s, "duration_s", "time per packet").range(0, 1).unit("s");
    c.param(&Params::source_key, "source_key", "key of the t.source feeding it");
    c.param(&Params::key, "key", "store key");
  }
  explicit Slow(const Params& p) : Probed(p.key), p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    ++consumed_;
    const std::int64_t emitted = Store::get().counter(p_.source_key + ".emitted").load();
    auto& max_in_flight = Store::get().counter(key_ + ".max_in_flight");
    if (emitted - consumed_ > max_in_flight) max_in_flight = emitted - consumed_;
    std::this_thread::sleep_for(std::chrono::duration<double>(p_.duration_s));
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }

 private:
  Params p_;
  std::int64_t consumed_ = 0;
};

class ParamsNode : public Node {
 public:
  struct Params {
    double gain = 1.0;
    std::int64_t window = 3;
    bool enabled = true;
    std::string mode = "fast";
    std::vector<double> offsets = {0.0, 0.0};
    std::string name;
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "value"};
  static void declare(Contract<Params>& c) {
    c.summary("parameters of every kind");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::gain, "gain", "multiplier").range(-10, 10);
    c.param(&Params::window, "window", "frames").range(1, 100);
    c.param(&Params::enabled, "enabled", "on/off");
    c.param(&Params::mode, "mode", "speed").choices({"fast", "slow"});
    c.param(&Params::offsets, "offsets", "x, y").size(2);
    c.param(&Params::name, "name", "a label").required();
  }
  explicit ParamsNode(const Params& p) : p_(p) {}
  Status process(const InputSet& in, OutputSet& out) override {
    out.emit(kOut, in.stamp(), msg::Scalar{p_.gain * in.get(kIn)->value + p_.offsets[0]});
    return Status::ok();
  }
  const Params& params() const { return p_; }

 private:
  Params p_;
};

class PoseSink : public Node {
 public:
  struct Params {};
  static constexpr Input<msg::Pose2D> kIn{"pose", "a pose"};
  static void declare(Contract<Params>& c) {
    c.summary("takes a pose");
    c.input(kIn);
  }
  explicit PoseSink(const Params&) {}
  Status process(const InputSet&, OutputSet&) override { return Status::ok(); }
};

class Overtake : public Node {
 public:
  struct Params {
    std::string key = "overtake";
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet"};
  static void declare(Contract<Params>& c) {
    c.summary("reentrant; the first call waits for a later one").reentrant();
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::key, "key", "store key");
  }
  explicit Overtake(const Params& p) : key_(p.key) {}
  Status process(const InputSet& in, OutputSet& out) override {
    auto& later = Store::get().counter(key_ + ".later_done");
    if (in.get(kIn)->value == 0.0) {
      // Guard only: with one worker thread nothing can overtake, and the test still holds.
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (later.load() == 0 && std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      Store::get().counter(key_ + ".overtaken") = later.load();
    }
    out.emit(kOut, *in.packet(kIn));
    if (in.get(kIn)->value != 0.0) later++;
    return Status::ok();
  }

 private:
  std::string key_;
};

class Gate : public Node {
 public:
  struct Params {
    std::string key = "gate";
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet, once the gate is open"};
  static void declare(Contract<Params>& c) {
    c.summary("blocks until <key>.open is set");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::key, "key", "store key");
  }
  explicit Gate(const Params& p) : key_(p.key) {}
  Status process(const InputSet& in, OutputSet& out) override {
    auto& open = Store::get().counter(key_ + ".open");
    Store::get().counter(key_ + ".entered")++;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (open.load() == 0 && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }

 private:
  std::string key_;
};

class Degrade : public Node {
 public:
  struct Params {
    std::int64_t every = 2;
    std::int64_t from = 0;
    std::string reason = "bad";
  };
  static constexpr Input<msg::Scalar> kIn{"in", "value"};
  static constexpr Output<msg::Scalar> kOut{"out", "the same packet"};
  static void declare(Contract<Params>& c) {
    c.summary("degrades on every `every`-th call");
    c.input(kIn);
    c.output(kOut);
    c.param(&Params::every, "every", "period of degraded calls").min(1);
    c.param(&Params::from, "from", "0-based first degraded call").min(0);
    c.param(&Params::reason, "reason", "degraded() reason");
  }
  explicit Degrade(const Params& p) : p_(p) {}
  Status open(Context& ctx) override {
    ctx_ = &ctx;
    return Status::ok();
  }
  Status process(const InputSet& in, OutputSet& out) override {
    const std::int64_t k = calls_++;
    if (k >= p_.from && (k - p_.from) % p_.every == 0) ctx_->degraded(p_.reason);
    out.emit(kOut, *in.packet(kIn));
    return Status::ok();
  }

 private:
  Params p_;
  Context* ctx_ = nullptr;
  std::int64_t calls_ = 0;
};

// Registers the test types above (names as in the file comment).
inline void add_test_types(NodeRegistry& r) {
  r.add(make_node_type<TestSource>("t.source"));
  r.add(make_node_type<Recorder>("t.record"));
  r.add(make_node_type<Accumulator>("t.accum"));
  r.add(make_node_type<Fail>("t.fail"));
  r.add(make_node_type<Slow>("t.slow"));
  r.add(make_node_type<ParamsNode>("t.params"));
  r.add(make_node_type<PoseSink>("t.pose"));
  r.add(make_node_type<Overtake>("t.overtake"));
  r.add(make_node_type<Gate>("t.gate"));
  r.add(make_node_type<Degrade>("t.degrade"));
}

}  // namespace furrow::test
