// SPDX-License-Identifier: Apache-2.0
#pragma once
// io.subscribe: a source that receives the packets an io.publish node of another graph (another
// machine) sends, as a concretely typed output: `type` names the message type, so the graph
// validator checks what `out` feeds (Contract::output_typed_by). docs/network.md.
//
// Stamps: replay mode passes them unchanged (the split graphs then give the single-process
// result); live mode converts them to this machine's clock, stamp - offset, where offset is the
// publisher's clock minus ours: `clock_offset` (fixed), or estimated (`offset_mode: ntp`, the
// default: request/reply on the publisher's time socket, best of the last 8 by round trip; until
// the first reply, the one-way bound from the heartbeats).
//
// Link: any frame (data or heartbeat) keeps it up; none for `link_timeout` declares it lost
// (counter link_lost, a warning, a Diagnostics packet), the next frame recovers it
// (link_recovered). Sequence holes are counted in `gaps`, undecodable frames in `decode_errors`
// (never fatal), a restarted publisher in `publisher_restarts`. The end-of-stream frame of the
// publisher's close() ends this source (`end_on_eos`; false: it counts as a lost link and the
// source waits for the publisher to come back). In replay mode produce() waits for the
// next packet, so the replay scheduler merges it by stamp exactly as if the station ran in this
// process; nothing at all for `replay_timeout` is an error.
//
// Peer trust: an endpoint on another machine uses ZeroMQ CURVE (`security: auto`): only a
// publisher holding the secret key of `curve_server_key` completes the handshake (a stand-in
// station is refused and counted, `handshake_failures`), and the publisher admits us by our key
// (`curve_key`). ZeroMQ refuses any message larger than the largest frame of any message type (an
// image pair within max_image_bytes; ZMQ_MAXMSGSIZE from wire::max_frame_size_any) before
// receiving it. Sequence numbers that jump
// implausibly far (more than max_seq_jump either way: a bogus frame, a publisher renumbering under
// the same session) are dropped and counted (`implausible_seq`); two consecutive frames agreeing
// on the new numbering resynchronise (`seq_resyncs`), so no single frame can silence the link.
//
//   - id: fixes
//     type: io.subscribe
//     params: {endpoint: "tcp://station:5560", time_endpoint: "tcp://station:5561", type: RangeBearing}
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>

#include <zmq.hpp>

#include "furrow/clock.hpp"
#include "furrow/msg/plain.hpp"
#include "furrow/node.hpp"
#include "io/curve.hpp"
#include "io/wire.hpp"

namespace furrow::io {

class Subscribe : public Node {
 public:
  struct Params {
    std::string endpoint = "tcp://localhost:5560";
    std::string time_endpoint = "tcp://localhost:5561";
    std::string type;
    double link_timeout = 1.0;
    std::string offset_mode = "ntp";
    double clock_offset = 0.0;
    double sync_period = 1.0;
    double replay_timeout = 60.0;
    bool end_on_eos = true;
    std::int64_t high_water_mark = 100;
    double diagnostics_period = 1.0;
    std::string security = "auto";
    std::string curve_key;
    std::string curve_server_key;
    std::int64_t max_seq_jump = 1000;
    std::int64_t max_image_bytes = 1920 * 1080 * 4;
  };
  static constexpr Output<AnyMessage> kOut{"out", "the received packets, of the message type `type`"};
  static constexpr Output<msg::Diagnostics> kDiagnostics{
      "diagnostics", "link state and counters: at link loss/recovery, and every diagnostics_period (live)"};

  static void declare(Contract<Params>& c);
  explicit Subscribe(const Params& p) : p_(p) {}

  Status open(Context& ctx) override;
  Status produce(OutputSet& out) override;
  Status close(Context& ctx) override;

  // The offset applied in live mode (publisher clock - ours, ns) and the NTP estimate's state.
  std::int64_t applied_offset_ns() const;
  const wire::ClockSync& clock_sync() const { return sync_; }
  bool link_up() const { return link_up_; }
  // The clock of elapsed time (link_timeout, replay_timeout, diagnostics_period, sync_period):
  // monotonic_ns unless replaced before open(). Stamps and the clock-offset measurements stay on
  // CLOCK_MONOTONIC. A test that owns this clock decides when time passes, so no scheduling
  // delay (a heartbeat thread descheduled for longer than link_timeout) can look like a lost link.
  void set_elapsed_clock(std::function<std::int64_t()> clock) { elapsed_ = std::move(clock); }

 private:
  enum class Event { kNone, kPacket, kEnd, kTypeMismatch };
  // `now`: CLOCK_MONOTONIC (stamps, one-way times); `elapsed`: elapsed_() (timeouts).
  Event on_frame(const zmq::message_t& m, std::int64_t now, std::int64_t elapsed, OutputSet& out);
  void poll_time_socket(std::int64_t elapsed);
  void emit_diagnostics(OutputSet& out, std::int64_t now, const std::string& message);
  void count(const std::string& what, std::int64_t n = 1);
  void poll_monitors();
  // Sequence plausibility of a data frame (seq) or a control frame (last data seq sent): true when
  // the frame belongs to the current numbering.
  bool plausible(std::uint64_t next_expected, bool data_frame, std::uint64_t seq);

  Params p_;
  Context* ctx_ = nullptr;
  bool live_ = false;
  std::optional<zmq::context_t> zmq_;
  std::optional<zmq::socket_t> data_;  // SUB
  std::optional<zmq::socket_t> time_;  // DEALER
  std::unique_ptr<net::HandshakeMonitor> data_monitor_, time_monitor_;
  wire::WireLimits limits_;
  bool curve_ = false;
  bool have_candidate_ = false;
  std::uint64_t candidate_ = 0;  // seq that would confirm an implausible jump
  wire::ClockSync sync_;
  std::deque<std::int64_t> one_way_;  // recent receive - send times (ns)
  std::function<std::int64_t()> elapsed_ = monotonic_ns;
  std::int64_t next_sync_ = 0, next_diag_ = 0;  // on elapsed_
  std::int64_t last_rx_ = 0;                    // on elapsed_
  bool link_up_ = false, ever_up_ = false;
  bool warned_never_up_ = false;  // live: nothing received within link_timeout of open()
  bool ended_ = false;  // the publisher's end-of-stream arrived (end_on_eos)
  Packet held_;         // a packet for the next produce() call
  std::string mismatched_type_;  // the type of the last frame that was not `type`
  std::uint64_t session_ = 0, next_seq_ = 0;
  Timestamp last_stamp_ = 0;
  std::map<std::string, std::int64_t> totals_;  // the counters, also for the diagnostics packet
};

}  // namespace furrow::io
