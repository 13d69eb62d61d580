// SPDX-License-Identifier: Apache-2.0
#include "io/subscribe.hpp"

#include <algorithm>
#include <chrono>
#include <thread>

#include "furrow/plugin.hpp"

namespace furrow::io {

namespace {
constexpr std::size_t kOneWayWindow = 32;
constexpr int kPollMs = 20;
}  // namespace

void Subscribe::declare(Contract<Params>& c) {
  c.summary("Receives the packets of an io.publish node of another graph (ZeroMQ), typed by `type`")
      .source()
      .thesis("7.1")
      .description(
          "`type` names the message type of `out`, so the validator checks what it feeds. Replay "
          "mode: stamps unchanged, produce() waits for the next packet (the replay scheduler then "
          "merges it by stamp as if the sender ran in this graph), the publisher's end-of-stream "
          "ends it. Live mode: stamps converted to this machine's CLOCK_MONOTONIC by the clock "
          "offset (fixed, one-way bound from heartbeats, or NTP-style exchange on "
          "time_endpoint). A link with no frame (data or heartbeat) for link_timeout is lost: "
          "counted, warned, and reported on `diagnostics`; recovery too. Sequence gaps, "
          "undecodable frames and publisher restarts are counted, never fatal; implausible "
          "sequence jumps are dropped and resynchronised. An endpoint on another machine is "
          "encrypted and authenticated with ZeroMQ CURVE (curve_key, curve_server_key; keys from "
          "furrow-keygen); messages larger than the largest frame of any message type are "
          "refused by ZeroMQ (ZMQ_MAXMSGSIZE).")
      .example(
          "- id: fixes\n  type: io.subscribe\n  params: {endpoint: \"tcp://station:5560\", "
          "time_endpoint: \"tcp://station:5561\", type: RangeBearing}");
  c.output_typed_by(kOut, "type");
  c.output(kDiagnostics);
  c.param(&Params::endpoint, "endpoint", "ZeroMQ address of the publisher, e.g. tcp://station:5560");
  c.param(&Params::time_endpoint, "time_endpoint",
          "address of the publisher's clock-sync socket; empty = no NTP-style sync");
  c.param(&Params::type, "type", "message type of `out` (the publisher's input type)")
      .choices(wire::codec_types())
      .required();
  c.param(&Params::link_timeout, "link_timeout",
          "no frame for this long = link lost (several publisher heartbeat periods)")
      .unit("s")
      .range(0.01, 600);
  c.param(&Params::offset_mode, "offset_mode",
          "live mode: clock offset applied to stamps: fixed (clock_offset), one_way (from "
          "heartbeats: min(receive - send), biased by the minimum latency), ntp (request/reply, "
          "error <= round trip / 2; one_way until the first reply)")
      .choices({"fixed", "one_way", "ntp"});
  c.param(&Params::clock_offset, "clock_offset",
          "publisher clock minus this machine's (fixed mode, and before any estimate)")
      .unit("s")
      .range(-1e9, 1e9);
  c.param(&Params::sync_period, "sync_period", "interval of clock-sync requests (live, ntp)")
      .unit("s")
      .range(0.01, 3600);
  c.param(&Params::replay_timeout, "replay_timeout",
          "replay mode: no frame at all for this long (publisher not running?) is an error")
      .unit("s")
      .range(0.1, 86400);
  c.param(&Params::end_on_eos, "end_on_eos",
          "the publisher's end-of-stream ends this source (false: keep waiting for a restart, "
          "live use)");
  c.param(&Params::high_water_mark, "high_water_mark", "frames queued before the publisher waits/drops")
      .range(1, 1000000);
  c.param(&Params::diagnostics_period, "diagnostics_period",
          "live mode: a diagnostics packet this often; 0 = only at link changes")
      .unit("s")
      .range(0, 3600);
  c.param(&Params::security, "security",
          "auto: CURVE when the endpoint is on another machine (not ipc://, not loopback), none "
          "otherwise; curve: always; none: never (accepts any publisher, in the clear)")
      .choices({"auto", "curve", "none"});
  c.param(&Params::curve_key, "curve_key",
          "CURVE: this subscriber's key pair (NAME.key from furrow-keygen, mode 0600); the "
          "publisher must list its NAME.pub in curve_clients");
  c.param(&Params::curve_server_key, "curve_server_key",
          "CURVE: the publisher's public key (its NAME.pub): only the holder of the matching "
          "secret key is taken for the station");
  c.param(&Params::max_seq_jump, "max_seq_jump",
          "a sequence number further than this from the expected one is dropped until a second "
          "frame confirms the new numbering (counters implausible_seq, seq_resyncs)")
      .range(1, 1000000000);
  c.param(&Params::max_image_bytes, "max_image_bytes",
          "largest image (rows x cols x element size) an ImageFrame / ImagePair may carry; it "
          "sets the largest message ZeroMQ accepts (ZMQ_MAXMSGSIZE: the largest frame of any "
          "type, an ImagePair)")
      .unit("B")
      .range(1, 1LL << 32);
}

void Subscribe::count(const std::string& what, std::int64_t n) {
  totals_[what] += n;
  ctx_->count(what, n);
}

Status Subscribe::open(Context& ctx) {
  ctx_ = &ctx;
  live_ = ctx.mode() == RunMode::kLive;
  limits_ = wire::WireLimits{};
  limits_.max_image_bytes = static_cast<std::uint64_t>(p_.max_image_bytes);
  curve_ = p_.security == "curve" ||
           (p_.security == "auto" && (!net::is_local_endpoint(p_.endpoint) ||
                                      (!p_.time_endpoint.empty() &&
                                       !net::is_local_endpoint(p_.time_endpoint))));
  net::CurveKeys own, server;
  if (curve_) {
    if (!net::curve_available()) {
      return Status::error("security: this libzmq has no CURVE support (zmq_has(\"curve\"))");
    }
    const std::string why = "endpoint '" + p_.endpoint +
                            "' is on another machine, so the link is encrypted and the publisher "
                            "authenticated (security: " + p_.security + ")";
    if (p_.curve_server_key.empty()) {
      return Status::error("parameter curve_server_key: " + why +
                           ": give the publisher's public key file (its NAME.pub from "
                           "furrow-keygen, docs/deploy.md), or security: none to accept any "
                           "publisher in the clear");
    }
    if (p_.curve_key.empty()) {
      return Status::error("parameter curve_key: " + why +
                           ": give this subscriber's key file (NAME.key from furrow-keygen)");
    }
    std::string error;
    if (!net::read_key_file(ctx.resolve_path(p_.curve_server_key).string(), false, &server,
                            &error)) {
      return Status::error("parameter curve_server_key: " + error);
    }
    if (!net::read_key_file(ctx.resolve_path(p_.curve_key).string(), true, &own, &error)) {
      return Status::error("parameter curve_key: " + error);
    }
  }
  auto secure = [&](zmq::socket_t& s) {
    if (!curve_) return;
    s.set(zmq::sockopt::curve_serverkey, server.public_key);
    s.set(zmq::sockopt::curve_publickey, own.public_key);
    s.set(zmq::sockopt::curve_secretkey, own.secret_key);
  };
  // Nothing larger than the largest frame of any message type (an image pair, for the image
  // bound max_image_bytes) is received at all: ZeroMQ drops the connection of a peer that sends
  // more before buffering it. Any type, not only `type`: a publisher of another type is then
  // reported as a type mismatch, not cut off without a word.
  const std::uint64_t max_message =
      std::max<std::uint64_t>(wire::max_frame_size_any(limits_), net::kMinMessageBound);
  try {
    zmq_.emplace(1);
    data_.emplace(*zmq_, zmq::socket_type::sub);
    data_->set(zmq::sockopt::rcvhwm, static_cast<int>(p_.high_water_mark));
    data_->set(zmq::sockopt::linger, 0);
    data_->set(zmq::sockopt::maxmsgsize, static_cast<std::int64_t>(max_message));
    data_->set(zmq::sockopt::subscribe, "");
    secure(*data_);
    const std::string id = std::to_string(reinterpret_cast<std::uintptr_t>(this));
    data_monitor_ = std::make_unique<net::HandshakeMonitor>(*zmq_, *data_, id + "-data");
    data_->connect(p_.endpoint);
  } catch (const zmq::error_t& e) {
    return Status::error("endpoint '" + p_.endpoint + "': cannot connect: " + e.what());
  }
  if (live_ && p_.offset_mode == "ntp" && !p_.time_endpoint.empty()) {
    try {
      time_.emplace(*zmq_, zmq::socket_type::dealer);
      time_->set(zmq::sockopt::linger, 0);
      time_->set(zmq::sockopt::sndhwm, 4);
      time_->set(zmq::sockopt::maxmsgsize, static_cast<std::int64_t>(net::kMinMessageBound));
      secure(*time_);
      const std::string id = std::to_string(reinterpret_cast<std::uintptr_t>(this));
      time_monitor_ = std::make_unique<net::HandshakeMonitor>(*zmq_, *time_, id + "-time");
      time_->connect(p_.time_endpoint);
    } catch (const zmq::error_t& e) {
      return Status::error("time_endpoint '" + p_.time_endpoint + "': cannot connect: " + e.what());
    }
  }
  if (curve_) ctx.info("CURVE to " + p_.endpoint + ": only the holder of " + p_.curve_server_key + "'s secret is accepted");
  const std::int64_t opened_at = elapsed_();
  last_rx_ = opened_at;
  next_sync_ = opened_at;
  next_diag_ = opened_at + static_cast<std::int64_t>(p_.diagnostics_period * 1e9);
  return Status::ok();
}

void Subscribe::poll_monitors() {
  const std::int64_t disconnects = data_monitor_ ? data_monitor_->disconnects() : 0;
  for (auto* m : {data_monitor_.get(), time_monitor_.get()}) {
    if (!m) continue;
    for (const std::string& ep : m->poll()) {
      const std::int64_t n = ++totals_["handshake_failures"];
      ctx_->count("handshake_failures");
      if (n <= 5 || n % 100 == 0) {
        ctx_->warning("handshake with " + (ep.empty() ? p_.endpoint : ep) +
                      " failed: the peer is not the publisher of curve_server_key, or does not "
                      "admit our key (or speaks no CURVE); nothing is taken from it");
      }
    }
  }
  // libzmq ends a connection for good after a protocol error (a message over ZMQ_MAXMSGSIZE, a
  // malformed command): connect again, so one bad message cannot cut the link for the rest of
  // the run. A connection that just dropped is reconnected by libzmq anyway; this does no harm.
  if (data_monitor_ && data_monitor_->disconnects() > disconnects) {
    try {
      data_->disconnect(p_.endpoint);
    } catch (const zmq::error_t&) {
      // Already gone (the protocol-error case).
    }
    try {
      data_->connect(p_.endpoint);
      count("reconnects");
    } catch (const zmq::error_t& e) {
      ctx_->warning("cannot reconnect to " + p_.endpoint + ": " + e.what());
    }
  }
}

bool Subscribe::plausible(std::uint64_t next_expected, bool data_frame, std::uint64_t seq) {
  const std::uint64_t jump = std::max(seq, next_expected) - std::min(seq, next_expected);
  if (jump <= static_cast<std::uint64_t>(p_.max_seq_jump)) {
    if (data_frame) have_candidate_ = false;
    return true;
  }
  if (data_frame && have_candidate_ && seq == candidate_) {
    // Two frames in a row agree on the new numbering: follow it.
    have_candidate_ = false;
    count("seq_resyncs");
    ctx_->info("sequence numbers of " + p_.endpoint + " resynchronised at " + std::to_string(seq));
    return true;
  }
  if (data_frame) {
    have_candidate_ = true;
    candidate_ = seq + 1;
  }
  const std::int64_t n = ++totals_["implausible_seq"];
  ctx_->count("implausible_seq");
  if (n <= 5) {
    ctx_->warning("frame with sequence number " + std::to_string(seq) + " from " + p_.endpoint +
                  ", " + std::to_string(next_expected) + " expected: dropped");
  }
  return false;
}

std::int64_t Subscribe::applied_offset_ns() const {
  if (p_.offset_mode != "fixed") {
    if (p_.offset_mode == "ntp" && sync_.valid()) return sync_.offset_ns();
    // receive - send = latency - offset, so -min(receive - send) bounds the offset from below.
    if (!one_way_.empty()) return -*std::min_element(one_way_.begin(), one_way_.end());
  }
  return from_seconds(p_.clock_offset);
}

void Subscribe::poll_time_socket(std::int64_t elapsed) {
  if (!time_) return;
  zmq::message_t m;
  while (time_->recv(m, zmq::recv_flags::dontwait)) {
    std::int64_t t1, t2, t3;
    if (wire::decode_sync_reply(m.data(), m.size(), t1, t2, t3)) {
      sync_.add(t1, t2, t3, monotonic_ns());
      count("clock_sync_replies");
    }
  }
  if (elapsed >= next_sync_) {
    const std::string req = wire::encode_sync_request(monotonic_ns());
    (void)time_->send(zmq::buffer(req), zmq::send_flags::dontwait);
    next_sync_ = elapsed + static_cast<std::int64_t>(p_.sync_period * 1e9);
  }
}

void Subscribe::emit_diagnostics(OutputSet& out, std::int64_t now, const std::string& message) {
  msg::Diagnostics d;
  d.source = ctx_->node_id();
  d.level = link_up_ ? msg::Diagnostics::Level::kOk : msg::Diagnostics::Level::kWarn;
  d.message = message;
  for (const auto& [k, v] : totals_) d.values[k] = static_cast<double>(v);
  d.values["link_up"] = link_up_ ? 1.0 : 0.0;
  d.values["seconds_since_rx"] = (elapsed_() - last_rx_) * 1e-9;
  d.values["clock_offset_s"] = to_seconds(applied_offset_ns());
  if (sync_.valid()) d.values["clock_sync_delay_s"] = to_seconds(sync_.delay_ns());
  // Live: this machine's clock (what live cameras stamp with); replay: the last packet's stamp.
  out.emit(kDiagnostics, live_ ? now : last_stamp_, std::move(d));
}

Subscribe::Event Subscribe::on_frame(const zmq::message_t& m, std::int64_t now,
                                     std::int64_t elapsed, OutputSet& out) {
  wire::FrameHeader h;
  Packet packet;
  std::string error;
  if (!wire::decode_frame(m.data(), m.size(), h, packet, error, limits_)) {
    if (totals_["decode_errors"] < 5) ctx_->warning("undecodable frame dropped: " + error);
    count("decode_errors");
    return Event::kNone;
  }
  last_rx_ = elapsed;
  if (h.session != session_) {
    if (session_ != 0) {
      count("publisher_restarts");
      ctx_->info("publisher restarted (new session)");
    }
    session_ = h.session;
    next_seq_ = h.kind == wire::FrameKind::kData ? h.seq : h.seq + 1;
    have_candidate_ = false;
    one_way_.clear();  // another process, possibly another machine: another clock
  }
  one_way_.push_back(now - h.send_ns);
  if (one_way_.size() > kOneWayWindow) one_way_.pop_front();
  // Data frames are numbered 1, 2, ...; heartbeats and the end carry the last number sent.
  const bool data = h.kind == wire::FrameKind::kData;
  const std::uint64_t last = data ? h.seq : h.seq + 1;
  if (plausible(next_seq_, data, last)) {
    const std::uint64_t distance = last > next_seq_ ? last - next_seq_ : next_seq_ - last;
    const bool resynced = distance > static_cast<std::uint64_t>(p_.max_seq_jump);
    if (!resynced && data && h.seq < next_seq_) {
      count("out_of_order");
      return Event::kNone;
    }
    // A resynchronised jump is a new numbering, not frames lost.
    if (!resynced && last > next_seq_) count("gaps", static_cast<std::int64_t>(last - next_seq_));
    next_seq_ = data || resynced ? last : std::max(next_seq_, last);
    if (data) next_seq_ = h.seq + 1;
  } else if (data) {
    return Event::kNone;  // dropped; a control frame still shows that the link is alive
  }
  if (!link_up_) {
    link_up_ = true;
    if (ever_up_) {
      count("link_recovered");
      ctx_->info("link to " + p_.endpoint + " recovered");
      emit_diagnostics(out, now, "link recovered");
    } else {
      ctx_->info("connected to " + p_.endpoint);
    }
    ever_up_ = true;
  }
  switch (h.kind) {
    case wire::FrameKind::kHeartbeat:
      count("heartbeats");
      return Event::kNone;
    case wire::FrameKind::kEnd:
      count("end_of_stream");
      link_up_ = false;
      if (!p_.end_on_eos) {  // the publisher closed and may come back: the link is lost now
        count("link_lost");
        ctx_->warning("publisher on " + p_.endpoint + " closed; waiting for it to come back");
        emit_diagnostics(out, now, "link lost: publisher closed");
      }
      return Event::kEnd;
    case wire::FrameKind::kData:
      break;
  }
  if (h.type != p_.type) {
    if (totals_["type_mismatch"] == 0) {
      ctx_->warning("received " + h.type + " but type is " + p_.type + ": dropped");
    }
    count("type_mismatch");
    mismatched_type_ = h.type;
    return Event::kTypeMismatch;
  }
  Timestamp stamp = h.stamp;
  if (live_ && __builtin_sub_overflow(h.stamp, applied_offset_ns(), &stamp)) {
    count("bad_stamps");  // no clock can be that far off: a bogus frame
    return Event::kNone;
  }
  count("messages");
  last_stamp_ = stamp;
  // Never in one batch with a diagnostics packet: the replay scheduler orders a batch by its
  // oldest stamp, which would move this packet ahead of others.
  if (out.emitted() > 0) held_ = packet.at(stamp);
  else out.emit(kOut, packet.at(stamp));
  return Event::kPacket;
}

Status Subscribe::produce(OutputSet& out) {
  if (!held_.empty()) {  // a packet that came with a diagnostics packet goes out alone, now
    out.emit(kOut, std::move(held_));
    held_ = Packet();
    return Status::ok();
  }
  if (ended_) return Status::end_of_stream();
  for (;;) {
    if (ctx_->stop_requested()) return Status::end_of_stream();
    // What has arrived first: in replay mode the scheduler may not have called for a while, and
    // frames waiting in the queue are no sign of a lost link.
    zmq::message_t m;
    while (data_->recv(m, zmq::recv_flags::dontwait)) {
      const Event e = on_frame(m, monotonic_ns(), elapsed_(), out);
      // Live: counted and dropped (a field link keeps running). Replay: every packet of the
      // stream would be dropped and the run would end "successfully" without it.
      if (e == Event::kTypeMismatch && !live_) {
        return Status::error("received " + mismatched_type_ + " from " + p_.endpoint +
                             " but parameter type is " + p_.type);
      }
      if (e == Event::kEnd && p_.end_on_eos) {
        ended_ = true;
        if (out.emitted() > 0) return Status::ok();  // the end comes with the next call
        return Status::end_of_stream();
      }
      if (out.emitted() > 0) return Status::ok();
    }
    const std::int64_t now = monotonic_ns(), elapsed = elapsed_();
    poll_monitors();
    if (live_) poll_time_socket(elapsed);
    if (link_up_ && elapsed - last_rx_ > static_cast<std::int64_t>(p_.link_timeout * 1e9)) {
      link_up_ = false;
      count("link_lost");
      ctx_->warning("link to " + p_.endpoint + " lost: nothing received for " +
                    std::to_string(p_.link_timeout) + " s");
      emit_diagnostics(out, now, "link lost");
      return Status::ok();
    }
    // A link that never came up was only "not connected" on the diagnostics output: a tractor
    // started with a wrong endpoint, or before its station, ran on odometry alone without a word
    // (issue 17 probe, also with a peer that sends half a ZMTP greeting and stalls).
    if (live_ && !ever_up_ && !warned_never_up_ &&
        elapsed - last_rx_ > static_cast<std::int64_t>(p_.link_timeout * 1e9)) {
      warned_never_up_ = true;
      count("no_publisher");
      ctx_->warning("nothing received from " + p_.endpoint + " in the first " +
                    std::to_string(p_.link_timeout) +
                    " s (link_timeout): is the publisher running, is the endpoint right? "
                    "Still waiting");
    }
    if (!live_ && elapsed - last_rx_ > static_cast<std::int64_t>(p_.replay_timeout * 1e9)) {
      return Status::error("nothing received from " + p_.endpoint + " for replay_timeout " +
                           std::to_string(p_.replay_timeout) + " s (is the publisher running?)");
    }
    if (live_ && p_.diagnostics_period > 0 && elapsed >= next_diag_) {
      next_diag_ = elapsed + static_cast<std::int64_t>(p_.diagnostics_period * 1e9);
      emit_diagnostics(out, now, link_up_ ? "link up" : (ever_up_ ? "link lost" : "not connected"));
      return Status::ok();
    }
    zmq::pollitem_t items[2] = {{static_cast<void*>(*data_), 0, ZMQ_POLLIN, 0},
                                {time_ ? static_cast<void*>(*time_) : nullptr, 0, ZMQ_POLLIN, 0}};
    try {
      zmq::poll(items, time_ ? 2 : 1, std::chrono::milliseconds(kPollMs));
    } catch (const zmq::error_t&) {
      // EINTR: a signal; stop_requested() says whether to end.
    }
  }
}

Status Subscribe::close(Context&) {
  if (data_) poll_monitors();
  data_monitor_.reset();
  time_monitor_.reset();
  time_.reset();
  data_.reset();
  zmq_.reset();
  return Status::ok();
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::Subscribe, "io.subscribe")
