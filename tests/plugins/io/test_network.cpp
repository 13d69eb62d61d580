// SPDX-License-Identifier: Apache-2.0
// io.publish -> io.subscribe on loopback (tcp://127.0.0.1 with ports the OS picks, or ipc:// in
// a per-process folder, so parallel test runs never collide):
//  - order, content and stamps preserved (1000 RangeBearing, lossless in replay mode);
//  - latency p50/p99 for a RangeBearing and a 640x480 BGR image (printed, recorded as properties);
//  - a publisher that dies (no end-of-stream) is a lost link after link_timeout, its restart is a
//    recovery; a graceful close ends the subscriber;
//  - live mode: fusion.ekf fed by 30 Hz odometry and by fixes over the link keeps producing a pose
//    for every increment while the link is lost (merge does not wait for the silent input), with
//    a growing covariance, and takes fixes again after the recovery; stamps are moved to the
//    subscriber's clock by the estimated offset (0 on one machine).
// Timeouts are generous: the assertions are about counts and order, never about speed.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/messages.hpp"
#include "furrow/registry.hpp"
#include "furrow/testing.hpp"
#include "io/curve.hpp"
#include "io/publish.hpp"
#include "io/subscribe.hpp"
#include "sanitizer.hpp"
#include "test_data.hpp"

namespace furrow::io {
namespace {

namespace fs = std::filesystem;
using furrow::testing::NodeHarness;

// CLOCK_MONOTONIC, the clock of live stamps and of the publisher's heartbeats.
std::int64_t now_ns() { return furrow::monotonic_ns(); }

// A folder for ipc:// sockets private to this process.
fs::path ipc_dir() {
  static const fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("furrow-net-" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}
std::string ipc(const std::string& name) { return "ipc://" + (ipc_dir() / name).string(); }
class RemoveIpcDir : public ::testing::Environment {
 public:
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(ipc_dir(), ec);
  }
};
[[maybe_unused]] ::testing::Environment* const kRemoveIpcDir =
    ::testing::AddGlobalTestEnvironment(new RemoveIpcDir);

// A Context for driving a node by hand (so a test can drop a publisher without close()).
class ManualContext final : public Context {
 public:
  std::string id = "manual", type = "io.publish";
  fs::path dir = fs::current_path();
  const std::string& node_id() const override { return id; }
  const std::string& node_type() const override { return type; }
  RunMode run_mode = RunMode::kReplay;
  std::atomic<bool> stop{false};
  RunMode mode() const override { return run_mode; }
  double realtime_factor() const override { return 0; }
  bool stop_requested() const override { return stop.load(); }
  const fs::path& graph_dir() const override { return dir; }
  void info(const std::string&) override {}
  void warning(const std::string& w) override {
    std::lock_guard<std::mutex> lock(mu);
    warnings.push_back(w);
  }
  std::vector<std::string> warnings_seen() {
    std::lock_guard<std::mutex> lock(mu);
    return warnings;
  }
  std::vector<std::string> warnings;
  void count(const std::string& c, std::int64_t d) override {
    {
      std::lock_guard<std::mutex> lock(mu);
      counters[c] += d;
    }
    changed.notify_all();
  }
  // Waits until counter `c` reaches `n`; the deadline only keeps a broken node from hanging the
  // test run (nothing here measures how long it took).
  bool wait_for_count(const std::string& c, std::int64_t n, double hang_guard_s = 120.0) {
    std::unique_lock<std::mutex> lock(mu);
    return changed.wait_for(lock, std::chrono::duration<double>(hang_guard_s),
                            [&] { return counters[c] >= n; });
  }
  std::int64_t counter(const std::string& c) {
    std::lock_guard<std::mutex> lock(mu);
    return counters[c];
  }
  std::mutex mu;
  std::condition_variable changed;
  std::map<std::string, std::int64_t> counters;
};

// A publisher driven by hand: open(), send(), and either close() or just destruction (a crash:
// no end-of-stream frame).
class ManualPublisher {
 public:
  explicit ManualPublisher(const std::string& params)
      : info_(make_node_type<Publish>("io.publish")),
        params_(make_params_from_yaml(info_, params)),
        node_(info_.create(params_.get())) {}
  bool open() { return node_->open(ctx_).is_ok(); }
  Status send(const Packet& p) {
    std::vector<Packet> slots{p};
    std::vector<OutputSet::Emission> sink;
    InputSet in(info_.contract, slots.data(), p.stamp());
    OutputSet out(info_.contract, sink);
    return node_->process(in, out);
  }
  Status close() { return node_->close(ctx_); }
  Publish& get() { return static_cast<Publish&>(*node_); }

 private:
  NodeTypeInfo info_;
  std::shared_ptr<void> params_;
  std::unique_ptr<Node> node_;
  ManualContext ctx_;
};

// A subscriber driven by hand on its own thread, with a context the test may watch while it runs
// (counters under a mutex) and a clock of elapsed time that only the test advances.
class ManualSubscriber {
 public:
  explicit ManualSubscriber(const std::string& params)
      : info_(make_node_type<Subscribe>("io.subscribe")),
        params_(make_params_from_yaml(info_, params)),
        node_(info_.create(params_.get())) {
    ctx_.type = "io.subscribe";
    static_cast<Subscribe&>(*node_).set_elapsed_clock([this] { return elapsed_ns.load(); });
  }
  bool open() { return node_->open(ctx_).is_ok(); }
  // produce() until the end of stream or an error (call on the subscriber's thread).
  Status run() {
    for (;;) {
      std::vector<OutputSet::Emission> sink;
      OutputSet out(info_.contract, sink);
      const Status st = node_->produce(out);
      for (auto& e : sink) emitted_[info_.contract.outputs[e.port].name].push_back(e.packet);
      if (!st.is_ok()) return st.is_end_of_stream() ? Status::ok() : st;
    }
  }
  // After run() returned.
  const std::vector<Packet>& outputs(const std::string& port) { return emitted_[port]; }
  ManualContext& context() { return ctx_; }
  std::atomic<std::int64_t> elapsed_ns{1'000'000'000'000};  // any start: only differences count

 private:
  NodeTypeInfo info_;
  std::shared_ptr<void> params_;
  std::unique_ptr<Node> node_;
  ManualContext ctx_;
  std::map<std::string, std::vector<Packet>> emitted_;
};

msg::RangeBearing fix(double range, double bearing) {
  msg::RangeBearing rb;
  rb.valid = true;
  rb.range = range;
  rb.bearing = bearing;
  rb.covariance << 0.05 * 0.05, 0, 0, 0.01 * 0.01;
  return rb;
}

TEST(Network, LoopbackPreservesOrderContentAndStamps) {
  NodeHarness<Publish> pub(
      "endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\nwait_subscribers: 1\n"
      "wait_timeout: 60\nhigh_water_mark: 10\n");
  ASSERT_TRUE(pub.open());
  const std::string ep = pub.get().bound_endpoint();
  ASSERT_EQ(ep.rfind("tcp://127.0.0.1:", 0), 0u) << ep;
  NodeHarness<Subscribe> sub("endpoint: \"" + ep +
                             "\"\ntime_endpoint: \"\"\ntype: RangeBearing\nreplay_timeout: 60\n"
                             "high_water_mark: 10\n");
  ASSERT_TRUE(sub.open());
  constexpr int kN = 1000;
  std::thread sender([&] {
    for (int i = 0; i < kN; ++i) {
      pub.push(Publish::kIn, Packet::make<msg::RangeBearing>(1'000'000'007LL * i - 5,
                                                             fix(1.0 + i * 1e-3, -0.5 + i * 1e-4)));
    }
    EXPECT_TRUE(pub.run());   // waits for the subscriber; then lossless with a 10-frame queue
    EXPECT_TRUE(pub.close()); // the end-of-stream frame ends the subscriber
  });
  const Status st = sub.produce();
  sender.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  const auto got = sub.outputs(Subscribe::kOut);
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kN));
  for (int i = 0; i < kN; ++i) {
    const auto& rb = got[i].get<msg::RangeBearing>();
    ASSERT_EQ(got[i].stamp(), 1'000'000'007LL * i - 5) << i;
    ASSERT_EQ(rb.range, 1.0 + i * 1e-3) << i;
    ASSERT_EQ(rb.bearing, -0.5 + i * 1e-4) << i;
    ASSERT_EQ(rb.covariance, fix(0, 0).covariance);
  }
  EXPECT_EQ(sub.counters().at("messages"), kN);
  EXPECT_EQ(sub.counters().count("gaps"), 0u);
  EXPECT_EQ(sub.counters().count("decode_errors"), 0u);
  EXPECT_EQ(sub.counters().at("end_of_stream"), 1);
  EXPECT_EQ(pub.counters().at("messages"), kN);
}

TEST(Network, TypeMismatchAndMissingCodecAreReported) {
  NodeHarness<Publish> pub("endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\n");
  ASSERT_TRUE(pub.open());
  pub.push(Publish::kIn, Packet::make(1, AnyMessage{}));
  const Status st = pub.run();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("message type 'Any' has no wire codec"), std::string::npos)
      << st.message();
  // A subscriber whose `type` is not one with a codec fails validation of its parameters.
  EXPECT_THROW(NodeHarness<Subscribe>("type: Bogus\n"), GraphError);

  // A publisher of another type, in replay: an error naming both types, not a quiet run that
  // drops every packet.
  NodeHarness<Publish> other("endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\n"
                             "wait_subscribers: 1\nwait_timeout: 60\n");
  ASSERT_TRUE(other.open());
  NodeHarness<Subscribe> sub("endpoint: \"" + other.get().bound_endpoint() +
                             "\"\ntime_endpoint: \"\"\ntype: RangeBearing\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  std::thread sender([&] {
    other.push(Publish::kIn, Packet::make<msg::Pose2D>(10, msg::Pose2D{}));
    EXPECT_TRUE(other.run());
    EXPECT_TRUE(other.close());
  });
  const Status got = sub.produce();
  sender.join();
  ASSERT_FALSE(got.is_ok());
  EXPECT_NE(got.message().find("received Pose2D"), std::string::npos) << got.message();
  EXPECT_NE(got.message().find("type is RangeBearing"), std::string::npos) << got.message();
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
}

// Latency = receive time - send time (one clock): encode, send, receive, decode.
void measure_latency(const std::string& type, const std::function<Packet(Timestamp)>& make,
                     int n, int spacing_ms) {
  NodeHarness<Publish> pub(
      "endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\nwait_subscribers: 1\n");
  ASSERT_TRUE(pub.open());
  NodeHarness<Subscribe> sub("endpoint: \"" + pub.get().bound_endpoint() +
                             "\"\ntime_endpoint: \"\"\ntype: " + type + "\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  // Ping-pong: packet i + 1 leaves after packet i arrived (plus `spacing_ms`), so no packet waits
  // behind another and what is measured is latency, not throughput.
  std::atomic<int> received{0};
  std::thread sender([&] {
    for (int i = 0; i < n; ++i) {
      while (received.load() < i) std::this_thread::sleep_for(std::chrono::microseconds(50));
      std::this_thread::sleep_for(std::chrono::milliseconds(spacing_ms));
      pub.push(Publish::kIn, make(now_ns()));
      EXPECT_TRUE(pub.run());
    }
    EXPECT_TRUE(pub.close());
  });
  std::vector<double> lat_us;
  for (int i = 0; i < n; ++i) {
    const Status st = sub.produce(1);
    const auto out = sub.outputs(Subscribe::kOut);
    if (!st.is_ok() || out.size() != static_cast<std::size_t>(i + 1)) {
      ADD_FAILURE() << "packet " << i << ": " << st.message();
      received = n;
      break;
    }
    lat_us.push_back((now_ns() - out.back().stamp()) * 1e-3);
    received = i + 1;
  }
  sender.join();
  ASSERT_EQ(lat_us.size(), static_cast<std::size_t>(n));
  const double p50 = percentile(lat_us, 0.5), p99 = percentile(lat_us, 0.99);
  std::printf("loopback tcp latency %s: n=%d p50=%.1f us p99=%.1f us max=%.1f us\n", type.c_str(),
              n, p50, p99, *std::max_element(lat_us.begin(), lat_us.end()));
  ::testing::Test::RecordProperty(type + "_p50_us", static_cast<int>(p50));
  ::testing::Test::RecordProperty(type + "_p99_us", static_cast<int>(p99));
  EXPECT_GT(p50, 0.0);
}

// Issue 17 probe: a live subscriber whose publisher never answers (not running, a wrong
// endpoint, or a peer that sends half a ZMTP greeting and stalls) said so only on its
// diagnostics output, as "not connected": nothing on stderr. It now warns once, naming the
// endpoint, when link_timeout has passed since open() without a frame, and counts no_publisher.
TEST(Network, LiveSubscriberWarnsWhenNothingEverArrives) {
  // A listening socket that accepts and never speaks ZMTP: the connection is up, no frame comes.
  const int lsock = ::socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(lsock, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(lsock, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ASSERT_EQ(::listen(lsock, 4), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(::getsockname(lsock, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const std::string ep = "tcp://127.0.0.1:" + std::to_string(ntohs(addr.sin_port));
  ManualSubscriber sub("endpoint: \"" + ep +
                       "\"\ntime_endpoint: \"\"\ntype: Scalar\nlink_timeout: 0.5\n"
                       "diagnostics_period: 0\n");
  ManualContext& seen = sub.context();
  seen.run_mode = RunMode::kLive;
  ASSERT_TRUE(sub.open());
  Status st = Status::ok();
  std::thread subscriber([&] { st = sub.run(); });
  // The subscriber's clock moves only here: 0.4 s (< link_timeout) first, then past it.
  sub.elapsed_ns += 400'000'000;
  EXPECT_FALSE(seen.wait_for_count("no_publisher", 1, 0.5)) << "warned before link_timeout";
  sub.elapsed_ns += 200'000'000;
  EXPECT_TRUE(seen.wait_for_count("no_publisher", 1)) << "never warned";
  sub.elapsed_ns += 5'000'000'000;
  seen.stop = true;
  subscriber.join();
  ::close(lsock);
  EXPECT_TRUE(st) << st.message();
  EXPECT_EQ(seen.counter("no_publisher"), 1) << "warned more than once";
  EXPECT_EQ(seen.counter("link_lost"), 0) << "a link that never came up is not lost";
  bool named = false;
  for (const auto& w : seen.warnings_seen()) named |= w.find("nothing received from " + ep) == 0;
  EXPECT_TRUE(named) << "no warning naming " << ep;
}

TEST(Network, LoopbackLatency) {
  FURROW_SKIP_UNDER_SANITIZER(
      "a latency measurement (200 VGA images through the byte-wise wire codec, minutes under a "
      "sanitizer); the other Network tests run the same publish/subscribe path");
  measure_latency("RangeBearing",
                  [](Timestamp t) { return Packet::make<msg::RangeBearing>(t, fix(5, 0.1)); }, 500, 2);
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(10, 200, 30));
  measure_latency("ImageFrame",
                  [&](Timestamp t) {
                    msg::ImageFrame f;
                    f.camera = "left";
                    f.image = img;
                    return Packet::make<msg::ImageFrame>(t, f);
                  },
                  200, 2);
}

// The subscriber's elapsed time is the test's: it stands still while a publisher is up (however
// late its heartbeats come on a loaded machine) and moves only once the first publisher is gone,
// so the link is lost exactly once, and only because nothing comes. Every wait is on an event
// (a counter); the deadlines only keep a broken node from hanging the run.
TEST(Network, LostLinkAndRestartAreDetectedAndCounted) {
  const std::string ep = ipc("link_loss");
  const std::string pub_params = "endpoint: \"" + ep +
                                 "\"\ntime_endpoint: \"\"\nheartbeat_period: 0.05\n"
                                 "wait_subscribers: 1\nwait_timeout: 120\nlinger: 1\n";
  ManualSubscriber sub("endpoint: \"" + ep +
                       "\"\ntime_endpoint: \"\"\ntype: Scalar\nlink_timeout: 0.6\n"
                       "replay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  ManualContext& seen = sub.context();
  Status st = Status::ok();
  std::thread subscriber([&] { st = sub.run(); });
  auto hang_guard = [&] {  // a stuck subscriber: move its clock past replay_timeout, it fails
    sub.elapsed_ns += 3'600'000'000'000;
  };
  {
    ManualPublisher first(pub_params);
    ASSERT_TRUE(first.open());
    for (int i = 0; i < 5; ++i) EXPECT_TRUE(first.send(Packet::make(i, msg::Scalar{1.0 * i})));
    if (!seen.wait_for_count("messages", 5)) hang_guard();
    // Heartbeats keep coming, on time or not: the link stays up, the clock stands still.
    if (!seen.wait_for_count("heartbeats", 3)) hang_guard();
    EXPECT_EQ(seen.counter("link_lost"), 0);
  }  // destroyed without close(): no end-of-stream, heartbeats stop, as if it crashed
  // Time passes now, 1 s (> link_timeout 0.6 s) a step, until the subscriber says the link is
  // lost (a heartbeat still in flight from the dead publisher may take one step more).
  for (int step = 0; step < 30 && seen.counter("link_lost") == 0; ++step) {
    sub.elapsed_ns += 1'000'000'000;
    seen.wait_for_count("link_lost", 1, 1.0);
  }
  EXPECT_EQ(seen.counter("link_lost"), 1) << "the dead publisher's link was never declared lost";
  {
    ManualPublisher second(pub_params);  // restarted on the same address
    ASSERT_TRUE(second.open());
    for (int i = 5; i < 10; ++i) EXPECT_TRUE(second.send(Packet::make(i, msg::Scalar{1.0 * i})));
    EXPECT_TRUE(second.close());  // graceful: the subscriber ends
  }
  std::thread guard([&] {
    if (!seen.wait_for_count("end_of_stream", 1)) hang_guard();
  });
  subscriber.join();
  guard.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  const auto& got = sub.outputs("out");
  ASSERT_EQ(got.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(got[i].get<msg::Scalar>().value, i);
  EXPECT_EQ(seen.counter("link_lost"), 1);
  EXPECT_EQ(seen.counter("link_recovered"), 1);
  EXPECT_EQ(seen.counter("publisher_restarts"), 1);
  EXPECT_EQ(seen.counter("gaps"), 0);
  const auto& diag = sub.outputs("diagnostics");
  ASSERT_EQ(diag.size(), 2u);
  EXPECT_EQ(diag[0].get<msg::Diagnostics>().message, "link lost");
  EXPECT_EQ(diag[0].get<msg::Diagnostics>().values.at("link_up"), 0.0);
  EXPECT_EQ(diag[1].get<msg::Diagnostics>().message, "link recovered");
  EXPECT_EQ(diag[1].get<msg::Diagnostics>().values.at("link_lost"), 1.0);
}

TEST(Network, GapsAndGarbageAreCountedNotFatal) {
  const std::string ep = ipc("garbage");
  NodeHarness<Subscribe> sub("endpoint: \"" + ep +
                             "\"\ntime_endpoint: \"\"\ntype: Scalar\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  std::thread sender([&] {
    zmq::context_t zctx(1);
    zmq::socket_t s(zctx, zmq::socket_type::xpub);
    s.bind(ep);
    zmq::message_t m;
    ASSERT_TRUE(s.recv(m));  // the subscription
    auto data = [](std::uint64_t seq, double v) {
      wire::FrameHeader h;
      h.session = 7;
      h.seq = seq;
      std::string f, e;
      wire::encode_data(Packet::make(static_cast<Timestamp>(seq), msg::Scalar{v}), h, f, e);
      return f;
    };
    s.send(zmq::buffer(data(1, 1)));
    s.send(zmq::buffer(std::string("garbage that is no frame")));
    std::string truncated = data(2, 2);
    truncated.pop_back();
    s.send(zmq::buffer(truncated));   // seq 2 lost this way: a gap of 1 when 3 comes
    s.send(zmq::buffer(data(3, 3)));
    s.send(zmq::buffer(data(6, 6)));  // 4, 5 missing
    wire::FrameHeader end;
    end.kind = wire::FrameKind::kEnd;
    end.session = 7;
    end.seq = 6;
    s.send(zmq::buffer(wire::encode_control(end)));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  const Status st = sub.produce();
  sender.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(sub.outputs(Subscribe::kOut).size(), 3u);
  EXPECT_EQ(sub.counters().at("decode_errors"), 2);
  EXPECT_EQ(sub.counters().at("gaps"), 3);
  EXPECT_EQ(sub.counters().at("messages"), 3);
}

// ---- live: the EKF keeps running on odometry while the fix link is down ------------------------

constexpr double kSpeed = 1.2;          // m/s along +x
constexpr double kStartX = 3.0, kStartY = 1.0;

// What the odometry source has emitted so far, for the station thread: the count, and the stamp
// and true x of the latest increment. The station's fixes are taken at those stamps and
// positions, so they agree with the odometry however the threads are scheduled.
struct OdometryLog {
  std::mutex mu;
  std::int64_t count = 0;
  Timestamp stamp = 0;
  double x = kStartX;
  std::int64_t stop_after = -1;  // set by the station: end when count reaches it
};
OdometryLog g_odometry;

// Live odometry stamped with CLOCK_MONOTONIC as a live camera would be, straight at kSpeed over
// the time that really passed. Paced at about 30 Hz only so that the run looks like one; nothing
// depends on the pace. It ends when the station has said how many increments are enough.
class OdometrySource : public Node {
 public:
  struct Params {};
  static constexpr Output<msg::MotionIncrement> kOut{"increment", "straight-line increments"};
  static void declare(Contract<Params>& c) {
    c.summary("live straight-line odometry").source();
    c.output(kOut);
  }
  explicit OdometrySource(const Params&) {}
  Status open(Context& ctx) override {
    ctx_ = &ctx;
    prev_ = now_ns();
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    g_odometry.stamp = prev_;
    return Status::ok();
  }
  Status produce(OutputSet& out) override {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    {
      std::lock_guard<std::mutex> lock(g_odometry.mu);
      if (g_odometry.stop_after >= 0 && g_odometry.count >= g_odometry.stop_after) {
        return Status::end_of_stream();
      }
    }
    std::this_thread::sleep_for(std::chrono::microseconds(33'333));
    const std::int64_t t = now_ns();
    msg::MotionIncrement m;
    m.dt = (t - prev_) * 1e-9;
    m.d_distance = kSpeed * m.dt;
    m.covariance << 1e-6, 0, 0, 1e-7;
    m.confidence = 1;
    out.emit(kOut, t, m);
    prev_ = t;
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    ++g_odometry.count;
    g_odometry.stamp = t;
    g_odometry.x += m.d_distance;
    return Status::ok();
  }

 private:
  Context* ctx_ = nullptr;
  std::int64_t prev_ = 0;
};

// A sink keeping every (stamp, value) of type T it gets, in a process-wide log.
template <class T>
class Collector : public Node {
 public:
  struct Params {};
  static constexpr Input<T> kIn{"in", "packets to keep"};
  static void declare(Contract<Params>& c) {
    c.summary("collects packets");
    c.input(kIn);
  }
  explicit Collector(const Params&) {}
  Status process(const InputSet& in, OutputSet&) override {
    std::lock_guard<std::mutex> lock(mu());
    log().emplace_back(in.stamp(), *in.get(kIn));
    return Status::ok();
  }
  static std::mutex& mu() {
    static std::mutex m;
    return m;
  }
  static std::vector<std::pair<Timestamp, T>>& log() {
    static std::vector<std::pair<Timestamp, T>> l;
    return l;
  }
};
using PoseCollector = Collector<msg::Pose2D>;
using DiagnosticsCollector = Collector<msg::Diagnostics>;

fs::path plugin_dir() {
  if (const char* p = std::getenv("FURROW_PLUGIN_PATH")) return fs::path(p);
  return fs::path(::furrow::test::binary_dir()) / "lib" / "furrow" / "plugins";
}

// The station's phases follow events, never the clock: fixes every 6 increments, the publisher
// dies, the subscriber's "link lost" arrives, 45 more increments on odometry alone, the
// publisher restarts (waiting for the subscriber to reconnect) and closes, 30 more increments.
// Deadlines are hang guards only (a hang fails through the watchdog's stop).
TEST(Network, LiveEkfRunsOnOdometryWhileTheLinkIsLost) {
  NodeRegistry reg;
  if (!reg.load_library(plugin_dir() / "libfurrow_fusion.so")) {
    GTEST_SKIP() << "fusion plugin not built in " << plugin_dir();
  }
  reg.add(make_node_type<Subscribe>("io.subscribe"));
  reg.add(make_node_type<OdometrySource>("test.odometry"));
  reg.add(make_node_type<PoseCollector>("test.poses"));
  reg.add(make_node_type<DiagnosticsCollector>("test.diagnostics"));
  const std::string ep = ipc("live_fix"), tep = ipc("live_time");
  const std::string yaml =
      "nodes:\n"
      "  - id: odo\n"
      "    type: test.odometry\n"
      "  - id: fixes\n"
      "    type: io.subscribe\n"
      "    params: {endpoint: \"" + ep + "\", time_endpoint: \"" + tep + "\", type: RangeBearing,"
      " link_timeout: 0.6, sync_period: 0.1, diagnostics_period: 0.5}\n"
      "  - id: ekf\n"
      "    type: fusion.ekf\n"
      "    params: {init: params, initial_pose: [3.0, 1.0, 0.0], initial_sigma: [0.05, 0.05, 0.02],"
      " max_future: 2.0, history_window: 30.0, history_capacity: 20000}\n"
      "    inputs: {increment: odo.increment, fix: fixes.out}\n"
      "  - id: poses\n"
      "    type: test.poses\n"
      "    inputs: {in: ekf.pose}\n"
      "  - id: link\n"
      "    type: test.diagnostics\n"
      "    inputs: {in: fixes.diagnostics}\n";
  const ValidatedGraph g = validate_graph(parse_graph_string(yaml, "live.yaml"), reg);
  PoseCollector::log().clear();
  DiagnosticsCollector::log().clear();
  {
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    g_odometry.count = 0;
    g_odometry.stamp = 0;
    g_odometry.x = kStartX;
    g_odometry.stop_after = -1;
  }
  std::atomic<bool> stop{false};
  // Polls a condition; false when `stop` was set (the watchdog's hang guard).
  auto wait_until = [&](const std::function<bool()>& cond) {
    while (!cond()) {
      if (stop) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return true;
  };
  auto increments = [] {
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    return g_odometry.count;
  };
  Timestamp gap_from = 0, gap_to = 0;  // odometry stamps: first publisher gone / second one up
  std::thread station([&] {
    auto send_fixes = [&](ManualPublisher& pub, int n) {
      for (int k = 0; k < n; ++k) {
        const std::int64_t at = increments() + 6;
        if (!wait_until([&] { return increments() >= at; })) return;
        Timestamp stamp;
        double x;
        {
          std::lock_guard<std::mutex> lock(g_odometry.mu);
          stamp = g_odometry.stamp;
          x = g_odometry.x;
        }
        EXPECT_TRUE(pub.send(Packet::make(stamp, fix(std::hypot(x, kStartY),
                                                     std::atan2(kStartY, x)))));
      }
    };
    const std::string params = "endpoint: \"" + ep + "\"\ntime_endpoint: \"" + tep +
                               "\"\nheartbeat_period: 0.05\nlinger: 1\n"
                               "wait_subscribers: 1\nwait_timeout: 120\n";
    {
      ManualPublisher first(params);
      ASSERT_TRUE(first.open());
      send_fixes(first, 5);
      std::lock_guard<std::mutex> lock(g_odometry.mu);
      gap_from = g_odometry.stamp;
    }  // crash: no end-of-stream
    // The subscriber's own "link lost" for this gap (stamped after the publisher died: an earlier
    // one would be a heartbeat late on a loaded machine, recovered since).
    if (!wait_until([&] {
          std::lock_guard<std::mutex> lock(DiagnosticsCollector::mu());
          for (const auto& [stamp, d] : DiagnosticsCollector::log()) {
            if (stamp > gap_from && d.message.rfind("link lost", 0) == 0) return true;
          }
          return false;
        })) {
      return;
    }
    const std::int64_t resume = increments() + 45;
    if (!wait_until([&] { return increments() >= resume; })) return;
    {
      std::lock_guard<std::mutex> lock(g_odometry.mu);
      gap_to = g_odometry.stamp;
    }
    ManualPublisher second(params);  // waits for the subscriber to reconnect
    ASSERT_TRUE(second.open());
    send_fixes(second, 5);
    EXPECT_TRUE(second.close());  // ends the subscriber
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    g_odometry.stop_after = g_odometry.count + 30;
  });
  RunOptions o;
  o.mode = RunMode::kLive;
  o.stop_flag = &stop;
  std::mutex done_mu;
  std::condition_variable done_cv;
  bool done = false;
  std::thread watchdog([&] {  // hang guard only: a hang must fail, not block the test run
    std::unique_lock<std::mutex> lock(done_mu);
    if (!done_cv.wait_for(lock, std::chrono::seconds(300), [&] { return done; })) stop = true;
  });
  const RunResult r = run_graph(g, o);
  {
    std::lock_guard<std::mutex> lock(done_mu);
    done = true;
  }
  done_cv.notify_all();
  watchdog.join();
  stop = true;  // a station still waiting gives up
  station.join();
  ASSERT_TRUE(r.status.is_ok()) << r.status.message();
  ASSERT_FALSE(r.stopped_by_signal) << "the live graph did not end by itself";
  std::map<std::string, std::int64_t> sub, ekf;
  for (const auto& n : r.nodes) {
    if (n.id == "fixes") sub = n.counters;
    if (n.id == "ekf") ekf = n.counters;
  }
  EXPECT_GE(sub["link_lost"], 1);
  EXPECT_EQ(sub["link_recovered"], sub["link_lost"]);
  EXPECT_EQ(sub["publisher_restarts"], 1);
  EXPECT_GE(sub["clock_sync_replies"], 1);
  EXPECT_EQ(ekf["accepted_fixes"], 10) << "fixes that agree with the odometry were not all taken";
  // A pose for every increment: the EKF never waited for the silent fix input.
  const auto& poses = PoseCollector::log();
  ASSERT_EQ(static_cast<std::int64_t>(poses.size()), increments());
  auto trace = [](const msg::Pose2D& p) { return p.covariance(0, 0) + p.covariance(1, 1); };
  double before = 1e9, late_in_gap = 0;
  for (const auto& [stamp, p] : poses) {
    if (stamp <= gap_from) before = std::min(before, trace(p));
    if (stamp <= gap_to) late_in_gap = trace(p);
  }
  const double after = trace(poses.back().second);
  std::printf("position variance trace: before the gap %.3g m^2, end of gap %.3g, after %.3g\n",
              before, late_in_gap, after);
  EXPECT_GT(late_in_gap, 1.5 * before) << "covariance did not grow on odometry alone";
  EXPECT_LT(after, late_in_gap) << "fixes after the recovery did not shrink it";
  {
    std::lock_guard<std::mutex> lock(g_odometry.mu);
    EXPECT_NEAR(poses.back().second.x, g_odometry.x, 0.05);
  }
  EXPECT_NEAR(poses.back().second.y, kStartY, 0.05);
  // One clock, so the true offset is 0; an NTP-style estimate can be off by at most half the
  // round trip of its sample (t1 - t0 >= 0 and t3 - t2 >= 0 on one clock). How long a round trip
  // takes depends on the machine's load, so only that bound is asserted; the offset and the
  // round trip are printed.
  const msg::Diagnostics* last = nullptr;
  for (const auto& [stamp, d] : DiagnosticsCollector::log()) {
    if (d.values.find("clock_sync_delay_s") == d.values.end()) continue;
    last = &d;
    EXPECT_LE(std::abs(d.values.at("clock_offset_s")), 0.5 * d.values.at("clock_sync_delay_s") + 1e-9)
        << "round trip of the best sample " << d.values.at("clock_sync_delay_s") << " s";
  }
  ASSERT_NE(last, nullptr) << "no diagnostics packet with a clock-sync estimate";
  std::printf("clock offset estimate (true 0) %.1f us, round trip of the best sample %.1f us\n",
              last->values.at("clock_offset_s") * 1e6, last->values.at("clock_sync_delay_s") * 1e6);
}

}  // namespace
}  // namespace furrow::io

// ---- peer trust (issue 17) ----------------------------------------------------------------------

namespace furrow::io {
namespace {

// A raw XPUB standing in for a publisher (or a hostile peer) on `ep`; returns after the
// subscriber's subscription arrived.
struct RawPublisher {
  zmq::context_t ctx{1};
  zmq::socket_t s{ctx, zmq::socket_type::xpub};
  explicit RawPublisher(const std::string& ep) {
    s.set(zmq::sockopt::xpub_verbose, 1);
    s.bind(ep);
    wait_subscription();
  }
  // Waits (bounded) for a subscription; false after `timeout_s`.
  bool wait_subscription(double timeout_s = 30.0) {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    zmq::message_t m;
    while (std::chrono::steady_clock::now() < until) {
      zmq::pollitem_t item{static_cast<void*>(s), 0, ZMQ_POLLIN, 0};
      if (zmq::poll(&item, 1, std::chrono::milliseconds(50)) <= 0) continue;
      if (!s.recv(m, zmq::recv_flags::dontwait)) continue;
      if (m.size() >= 1 && static_cast<const unsigned char*>(m.data())[0] == 1) return true;
    }
    return false;
  }
  static std::string data(std::uint64_t session, std::uint64_t seq, double v) {
    wire::FrameHeader h;
    h.session = session;
    h.seq = seq;
    std::string f, e;
    wire::encode_data(Packet::make(static_cast<Timestamp>(seq % 1000000), msg::Scalar{v}), h, f, e);
    return f;
  }
  void send(const std::string& frame) { s.send(zmq::buffer(frame)); }
  void end(std::uint64_t session, std::uint64_t seq) {
    wire::FrameHeader h;
    h.kind = wire::FrameKind::kEnd;
    h.session = session;
    h.seq = seq;
    send(wire::encode_control(h));
  }
};

// One frame numbered 2^63 (a bogus peer, a corrupted counter) must not make every later frame
// `out_of_order`: the link resynchronises and counts it.
TEST(Network, BogusSequenceNumberDoesNotSilenceTheLink) {
  const std::string ep = ipc("bogus_seq");
  NodeHarness<Subscribe> sub("endpoint: \"" + ep +
                             "\"\ntime_endpoint: \"\"\ntype: Scalar\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  std::thread sender([&] {
    RawPublisher pub(ep);
    for (std::uint64_t i = 1; i <= 5; ++i) pub.send(RawPublisher::data(7, i, double(i)));
    pub.send(RawPublisher::data(7, std::uint64_t{1} << 63, -1.0));  // bogus
    for (std::uint64_t i = 6; i <= 10; ++i) pub.send(RawPublisher::data(7, i, double(i)));
    pub.end(7, 10);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  const Status st = sub.produce();
  sender.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  const auto got = sub.outputs(Subscribe::kOut);
  std::vector<double> values;
  for (const auto& p : got) values.push_back(p.get<msg::Scalar>().value);
  std::vector<double> want;
  for (int i = 1; i <= 10; ++i) want.push_back(i);
  EXPECT_EQ(values, want) << "the frames after the bogus one were dropped";
  const auto& c = sub.counters();
  EXPECT_EQ(c.count("out_of_order"), 0u);
  EXPECT_GE(c.count("implausible_seq") ? c.at("implausible_seq") : 0, 1);
  EXPECT_LT(c.count("gaps") ? c.at("gaps") : 0, 1000) << "a bogus jump counted as lost frames";
}

// A publisher that restarts with the same session id (a bug, or a clone) and numbers from 1
// again: after a short resynchronisation the link carries its frames, counted.
TEST(Network, PublisherRenumberingFromOneResynchronises) {
  const std::string ep = ipc("renumber");
  NodeHarness<Subscribe> sub("endpoint: \"" + ep +
                             "\"\ntime_endpoint: \"\"\ntype: Scalar\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  std::thread sender([&] {
    RawPublisher pub(ep);
    for (std::uint64_t i = 5000; i < 5010; ++i) pub.send(RawPublisher::data(9, i, 1.0));
    for (std::uint64_t i = 1; i <= 20; ++i) pub.send(RawPublisher::data(9, i, 2.0));
    pub.end(9, 20);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  const Status st = sub.produce();
  sender.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  int second = 0;
  for (const auto& p : sub.outputs(Subscribe::kOut)) second += p.get<msg::Scalar>().value == 2.0;
  EXPECT_GE(second, 18) << "the renumbered stream stayed silenced";
  EXPECT_GE(sub.counters().count("seq_resyncs") ? sub.counters().at("seq_resyncs") : 0, 1);
}

// A message far larger than any frame (the largest: an image pair within max_image_bytes) is
// refused by ZeroMQ before it is received whole (ZMQ_MAXMSGSIZE), never decoded.
TEST(Network, OversizedMessageIsRefusedBeforeItIsReceived) {
  const std::string ep = ipc("oversized");
  NodeHarness<Subscribe> sub("endpoint: \"" + ep +
                             "\"\ntime_endpoint: \"\"\ntype: Scalar\nreplay_timeout: 60\n");
  ASSERT_TRUE(sub.open());
  std::thread sender([&] {
    RawPublisher pub(ep);
    std::string huge = RawPublisher::data(3, 1, 1.0);
    huge.resize(64u << 20, 'x');  // 64 MiB
    pub.send(huge);
    // libzmq drops the connection of a peer that exceeds the bound; the subscriber reconnects.
    // (Without the bound nothing reconnects: go on after the timeout.)
    const bool again = pub.wait_subscription(5.0);
    std::printf("resubscribed: %d\n", again ? 1 : 0);
    pub.send(RawPublisher::data(3, 2, 2.0));
    pub.end(3, 2);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  });
  const Status st = sub.produce();
  sender.join();
  ASSERT_TRUE(st.is_ok()) << st.message();
  EXPECT_EQ(sub.counters().count("decode_errors"), 0u) << "the 64 MiB message was received whole";
  ASSERT_EQ(sub.outputs(Subscribe::kOut).size(), 1u);
  EXPECT_EQ(sub.outputs(Subscribe::kOut)[0].get<msg::Scalar>().value, 2.0);
}

// The publisher binds loopback unless told otherwise; every interface (`*`) only when asked.
TEST(Network, PublisherBindsLoopbackByDefaultAndAnyInterfaceOnlyWhenAsked) {
  // The defaults (fixed ports: checked without binding them, tests run in parallel).
  EXPECT_EQ(Publish::Params{}.endpoint.rfind("tcp://127.0.0.1:", 0), 0u) << Publish::Params{}.endpoint;
  EXPECT_EQ(Publish::Params{}.time_endpoint.rfind("tcp://127.0.0.1:", 0), 0u);
  NodeHarness<Publish> any("endpoint: \"tcp://*:*\"\ntime_endpoint: \"\"\n");
  const Status st = any.open();
  ASSERT_FALSE(st.is_ok()) << "bound every interface without being asked";
  EXPECT_NE(st.message().find("endpoint"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace furrow::io

namespace furrow::io {
namespace {

// Key pairs as furrow-keygen writes them, in a folder of this process.
struct Keys {
  fs::path dir = ipc_dir() / "keys";
  Keys() {
    for (const char* name : {"station", "tractor", "rogue"}) {
      net::CurveKeys k;
      std::string error;
      EXPECT_TRUE(net::generate_keys(&k, &error)) << error;
      EXPECT_TRUE(net::write_key_files(dir.string(), name, k, true, &error)) << error;
    }
  }
  std::string key(const char* name) const { return (dir / (std::string(name) + ".key")).string(); }
  std::string pub(const char* name) const { return (dir / (std::string(name) + ".pub")).string(); }
};

std::string curve_pub_params(const Keys& k, const char* server, const char* clients) {
  return "endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\nsecurity: curve\ncurve_key: " +
         k.key(server) + "\ncurve_clients: " + clients + "\n";
}
std::string curve_sub_params(const std::string& ep, const Keys& k, const char* own,
                             const char* server, double timeout) {
  return "endpoint: \"" + ep + "\"\ntime_endpoint: \"\"\ntype: Scalar\nsecurity: curve\n"
         "curve_key: " + k.key(own) + "\ncurve_server_key: " + k.pub(server) +
         "\nreplay_timeout: " + std::to_string(timeout) + "\n";
}

// Issue 17: "a peer 0.5 m off was accepted as the station". With CURVE the tractor takes fixes only
// from the holder of the station's secret key, and the station serves only the tractor's key.
TEST(Network, CurveTakesFixesOnlyFromTheStationAndServesOnlyTheTractor) {
  if (!net::curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  const Keys k;
  // The real pair: station publishes, tractor receives.
  {
    NodeHarness<Publish> pub(curve_pub_params(k, "station", k.pub("tractor").c_str()) +
                             "wait_subscribers: 1\nwait_timeout: 60\n");
    ASSERT_TRUE(pub.open());
    NodeHarness<Subscribe> sub(curve_sub_params(pub.get().bound_endpoint(), k, "tractor",
                                                "station", 60));
    ASSERT_TRUE(sub.open());
    std::thread sender([&] {
      for (int i = 0; i < 5; ++i) pub.push(Publish::kIn, Packet::make(i, msg::Scalar{1.0 * i}));
      EXPECT_TRUE(pub.run());
      EXPECT_TRUE(pub.close());
    });
    const Status st = sub.produce();
    sender.join();
    ASSERT_TRUE(st.is_ok()) << st.message();
    EXPECT_EQ(sub.outputs(Subscribe::kOut).size(), 5u);
    EXPECT_EQ(pub.counters().at("clients_rejected"), 0);
    EXPECT_GE(pub.counters().at("clients_accepted"), 1);
  }
  // A stand-in station (another key pair) answering on the address the tractor connects to:
  // nothing is taken from it, and the failed handshakes are counted.
  {
    NodeHarness<Publish> rogue(curve_pub_params(k, "rogue", "any"));
    ASSERT_TRUE(rogue.open());
    NodeHarness<Subscribe> sub(curve_sub_params(rogue.get().bound_endpoint(), k, "tractor",
                                                "station", 5));
    ASSERT_TRUE(sub.open());
    std::atomic<bool> done{false};
    std::thread sender([&] {
      for (int i = 0; !done && i < 500; ++i) {
        rogue.push(Publish::kIn, Packet::make(i, msg::Scalar{-1.0}));
        EXPECT_TRUE(rogue.run());
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    const Status st = sub.produce();  // replay_timeout: nothing received
    done = true;
    sender.join();
    EXPECT_FALSE(st.is_ok());
    EXPECT_TRUE(sub.outputs(Subscribe::kOut).empty()) << "took a fix from a stand-in station";
    EXPECT_GE(sub.counters().count("handshake_failures") ? sub.counters().at("handshake_failures") : 0, 1);
    EXPECT_TRUE(rogue.close());
  }
  // A subscriber the station does not know (its key is not in curve_clients), and one without
  // CURVE at all: refused, counted at the station, nothing delivered.
  for (const char* who : {"rogue", "plain"}) {
    NodeHarness<Publish> pub(curve_pub_params(k, "station", k.pub("tractor").c_str()));
    ASSERT_TRUE(pub.open());
    const std::string ep = pub.get().bound_endpoint();
    NodeHarness<Subscribe> sub(std::string(who) == "plain"
                                   ? "endpoint: \"" + ep + "\"\ntime_endpoint: \"\"\ntype: Scalar\n"
                                     "security: none\nreplay_timeout: 3\n"
                                   : curve_sub_params(ep, k, "rogue", "station", 3));
    ASSERT_TRUE(sub.open());
    std::atomic<bool> done{false};
    std::thread sender([&] {
      for (int i = 0; !done && i < 500; ++i) {
        pub.push(Publish::kIn, Packet::make(i, msg::Scalar{1.0}));
        EXPECT_TRUE(pub.run());
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
    });
    const Status st = sub.produce();
    done = true;
    sender.join();
    EXPECT_FALSE(st.is_ok()) << who;
    EXPECT_TRUE(sub.outputs(Subscribe::kOut).empty()) << who << " was served";
    EXPECT_TRUE(pub.close());
    if (std::string(who) == "rogue") {
      EXPECT_GE(pub.counters().at("clients_rejected"), 1);
      bool warned = false;
      for (const auto& w : pub.warnings()) warned |= w.find("curve_clients") != std::string::npos;
      EXPECT_TRUE(warned);
    }
  }
}

// An endpoint that reaches another machine needs keys unless `security: none` is given; key files
// are checked (a secret readable by others, a malformed line) with the file and line named.
TEST(Network, NetworkEndpointsNeedKeysAndKeyFilesAreChecked) {
  if (!net::curve_available()) GTEST_SKIP() << "libzmq without CURVE";
  const Keys k;
  // 192.0.2.1 (TEST-NET-1) is not on this machine; the checks come before any bind or connect.
  NodeHarness<Publish> pub("endpoint: \"tcp://192.0.2.1:5560\"\ntime_endpoint: \"\"\n");
  Status st = pub.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("parameter curve_key"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("security: none"), std::string::npos) << st.message();
  NodeHarness<Subscribe> sub("endpoint: \"tcp://192.0.2.1:5560\"\ntime_endpoint: \"\"\ntype: Scalar\n");
  st = sub.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("parameter curve_server_key"), std::string::npos) << st.message();
  NodeHarness<Subscribe> plain("endpoint: \"tcp://192.0.2.1:5560\"\ntime_endpoint: \"\"\n"
                               "type: Scalar\nsecurity: none\n");
  EXPECT_TRUE(plain.open());
  EXPECT_TRUE(plain.close());
  // A secret key readable by others is refused.
  fs::permissions(k.key("station"), fs::perms::group_read | fs::perms::others_read,
                  fs::perm_options::add);
  NodeHarness<Publish> open_key(curve_pub_params(k, "station", "any"));
  st = open_key.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("chmod 600"), std::string::npos) << st.message();
  // A public key where a key pair is needed, and a malformed line: file and line named.
  NodeHarness<Publish> pub_only("endpoint: \"tcp://127.0.0.1:*\"\ntime_endpoint: \"\"\n"
                                "security: curve\ncurve_key: " + k.pub("station") +
                                "\ncurve_clients: any\n");
  st = pub_only.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("no secret key"), std::string::npos) << st.message();
  const fs::path bad = k.dir / "bad.pub";
  {
    std::ofstream f(bad);
    f << "# comment\npublic = \"not a key\"\n";
  }
  NodeHarness<Publish> bad_clients(curve_pub_params(k, "tractor", bad.c_str()));
  fs::permissions(k.key("tractor"), fs::perms::owner_read | fs::perms::owner_write,
                  fs::perm_options::replace);
  st = bad_clients.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find(bad.string() + ":2"), std::string::npos) << st.message();
  // Binding every interface needs to be asked for.
  NodeHarness<Publish> any("endpoint: \"tcp://0.0.0.0:*\"\ntime_endpoint: \"\"\nsecurity: none\n");
  st = any.open();
  ASSERT_FALSE(st.is_ok());
  EXPECT_NE(st.message().find("bind_all_interfaces"), std::string::npos) << st.message();
  NodeHarness<Publish> asked("endpoint: \"tcp://0.0.0.0:*\"\ntime_endpoint: \"\"\nsecurity: none\n"
                             "bind_all_interfaces: true\n");
  EXPECT_TRUE(asked.open());
  EXPECT_TRUE(asked.close());
}

TEST(Network, KeygenWritesAPrivateKeyPairAndNeverOverwrites) {
  const fs::path tool = fs::path(::furrow::test::binary_dir()) / "bin" / "furrow-keygen";
  if (!fs::exists(tool)) GTEST_SKIP() << "furrow-keygen not built";
  const fs::path dir = ipc_dir() / "keygen";
  fs::remove_all(dir);
  const std::string cmd = "'" + tool.string() + "' station --dir '" + dir.string() + "' > /dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const auto key_perms = fs::status(dir / "station.key").permissions();
  EXPECT_EQ(key_perms & (fs::perms::group_all | fs::perms::others_all), fs::perms::none);
  net::CurveKeys pair, pub;
  std::string error;
  ASSERT_TRUE(net::read_key_file((dir / "station.key").string(), true, &pair, &error)) << error;
  ASSERT_TRUE(net::read_key_file((dir / "station.pub").string(), false, &pub, &error)) << error;
  EXPECT_EQ(pair.public_key, pub.public_key);
  EXPECT_TRUE(pub.secret_key.empty());
  EXPECT_NE(std::system((cmd + " 2>/dev/null").c_str()), 0) << "overwrote an existing key";
  ASSERT_EQ(std::system(("'" + tool.string() + "' station --force --dir '" + dir.string() +
                         "' > /dev/null").c_str()),
            0);
  net::CurveKeys again;
  ASSERT_TRUE(net::read_key_file((dir / "station.key").string(), true, &again, &error)) << error;
  EXPECT_NE(again.public_key, pair.public_key);
}

// Which endpoints stay on this machine (no CURVE needed) and which bind every interface.
TEST(Network, EndpointClassification) {
  for (const char* local : {"ipc:///tmp/x", "inproc://x", "tcp://127.0.0.1:5560", "tcp://127.0.0.1:*",
                            "tcp://localhost:5560", "tcp://[::1]:5560", "tcp://lo:5560"}) {
    EXPECT_TRUE(net::is_local_endpoint(local)) << local;
  }
  for (const char* remote : {"tcp://station:5560", "tcp://192.168.1.20:5560", "tcp://wlan0:5560",
                             "tcp://*:5560", "tcp://0.0.0.0:5560", "tcp://10.0.0.1;192.168.1.2:5560"}) {
    EXPECT_FALSE(net::is_local_endpoint(remote)) << remote;
  }
  for (const char* any : {"tcp://*:5560", "tcp://0.0.0.0:*", "tcp://[::]:5560", "tcp://:5560"}) {
    EXPECT_TRUE(net::binds_every_interface(any)) << any;
  }
  for (const char* one : {"tcp://127.0.0.1:5560", "tcp://wlan0:5560", "ipc:///tmp/x"}) {
    EXPECT_FALSE(net::binds_every_interface(one)) << one;
  }
}

}  // namespace
}  // namespace furrow::io
