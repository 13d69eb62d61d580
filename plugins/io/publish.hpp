// SPDX-License-Identifier: Apache-2.0
#pragma once
// io.publish: sends every packet of its input, of any message type with a wire codec, to the
// io.subscribe nodes of other graphs (other machines) over ZeroMQ. docs/network.md.
//
// Each packet becomes one frame (io/wire.hpp): type name, stamp (int64 ns, exact), sequence number,
// payload. A heartbeat goes out every `heartbeat_period` even when no packet does, so subscribers
// can tell a quiet link from a lost one; close() sends an end-of-stream frame, so a replaying
// subscriber ends cleanly. A second socket (`time_endpoint`) answers clock-sync requests
// (NTP-style) with this machine's CLOCK_MONOTONIC, the clock live cameras stamp with.
//
// Delivery: replay mode is lossless (a full queue makes process() wait: back-pressure on the
// station's graph); live mode never waits: a packet that finds the queue full is dropped and
// counted (`dropped_queue_full`), and the subscriber sees the gap in the sequence numbers.
// `wait_subscribers` makes the first packet (or close()) wait for that many subscribers, so that
// in replay mode none of the packets is sent before the tractor listens.
//
// Peer trust: the sockets bind loopback by default; a named interface (tcp://wlan0:5560) or an
// address must be given to reach another machine, and every interface (`*`) only with
// `bind_all_interfaces`. An endpoint that leaves this machine uses ZeroMQ CURVE (`security: auto`):
// the traffic is encrypted, subscribers know this is the station (only the holder of `curve_key`
// can complete the handshake), and only the subscribers whose public keys are in `curve_clients`
// are admitted (a ZAP handler; others are refused and counted, `clients_rejected`).
// ZMQ_MAXMSGSIZE bounds what a peer may send to these sockets (subscriptions, clock-sync
// requests: a few bytes).
//
//   - id: publish
//     type: io.publish
//     params: {endpoint: "tcp://wlan0:5560", time_endpoint: "tcp://wlan0:5561",
//              curve_key: /etc/furrow/keys/station.key, curve_clients: /etc/furrow/keys/tractor.pub}
//     inputs: {in: range.range}
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <zmq.hpp>

#include "furrow/node.hpp"
#include "io/curve.hpp"
#include "io/wire.hpp"

namespace furrow::io {

class Publish : public Node {
 public:
  struct Params {
    std::string endpoint = "tcp://127.0.0.1:5560";
    std::string time_endpoint = "tcp://127.0.0.1:5561";
    bool bind_all_interfaces = false;
    std::string security = "auto";
    std::string curve_key;
    std::string curve_clients;
    double heartbeat_period = 0.2;
    std::int64_t wait_subscribers = 0;
    double wait_timeout = 60.0;
    std::int64_t high_water_mark = 100;
    double linger = 5.0;
  };
  static constexpr Input<AnyMessage> kIn{"in", "packets to send (any type with a wire codec)"};

  static void declare(Contract<Params>& c);
  explicit Publish(const Params& p) : p_(p) {}
  ~Publish() override;

  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status close(Context& ctx) override;

  // Where the sockets are bound (a "*" port resolved), for tests and logs.
  const std::string& bound_endpoint() const { return bound_; }
  const std::string& bound_time_endpoint() const { return bound_time_; }

 private:
  void heartbeat_loop();
  void time_server_loop();
  Status wait_for_subscribers();
  void read_subscriptions();  // precondition: mu_ held
  void stop_threads();
  std::string control_frame(wire::FrameKind kind) const;  // heartbeat or end, with the last seq
  void report_clients();  // ZAP rejections, from the node's own thread

  Params p_;
  Context* ctx_ = nullptr;
  std::optional<zmq::context_t> zmq_;
  std::unique_ptr<net::ZapHandler> zap_;  // CURVE with curve_clients: admits listed keys only
  bool curve_ = false;
  std::optional<zmq::socket_t> data_;  // XPUB, guarded by mu_
  std::optional<zmq::socket_t> time_;  // ROUTER, used by the time-server thread only
  std::string bound_, bound_time_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::atomic<bool> quit_{false};
  std::thread heartbeat_, time_server_;
  std::uint64_t session_ = 0;
  std::atomic<std::uint64_t> seq_{0};
  std::int64_t subscribers_ = 0;  // subscribe messages seen (guarded by mu_)
  bool waited_ = false;
};

}  // namespace furrow::io
