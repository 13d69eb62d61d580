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
          "undecodable frames and publisher restarts are counted, never fatal.")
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
}

void Subscribe::count(const std::string& what, std::int64_t n) {
  totals_[what] += n;
  ctx_->count(what, n);
}

Status Subscribe::open(Context& ctx) {
  ctx_ = &ctx;
  live_ = ctx.mode() == RunMode::kLive;
  try {
    zmq_.emplace(1);
    data_.emplace(*zmq_, zmq::socket_type::sub);
    data_->set(zmq::sockopt::rcvhwm, static_cast<int>(p_.high_water_mark));
    data_->set(zmq::sockopt::linger, 0);
    data_->set(zmq::sockopt::subscribe, "");
    data_->connect(p_.endpoint);
  } catch (const zmq::error_t& e) {
    return Status::error("endpoint '" + p_.endpoint + "': cannot connect: " + e.what());
  }
  if (live_ && p_.offset_mode == "ntp" && !p_.time_endpoint.empty()) {
    try {
      time_.emplace(*zmq_, zmq::socket_type::dealer);
      time_->set(zmq::sockopt::linger, 0);
      time_->set(zmq::sockopt::sndhwm, 4);
      time_->connect(p_.time_endpoint);
    } catch (const zmq::error_t& e) {
      return Status::error("time_endpoint '" + p_.time_endpoint + "': cannot connect: " + e.what());
    }
  }
  const std::int64_t opened_at = monotonic_ns();
  last_rx_ = opened_at;
  next_sync_ = opened_at;
  next_diag_ = opened_at + static_cast<std::int64_t>(p_.diagnostics_period * 1e9);
  return Status::ok();
}

std::int64_t Subscribe::applied_offset_ns() const {
  if (p_.offset_mode != "fixed") {
    if (p_.offset_mode == "ntp" && sync_.valid()) return sync_.offset_ns();
    // receive - send = latency - offset, so -min(receive - send) bounds the offset from below.
    if (!one_way_.empty()) return -*std::min_element(one_way_.begin(), one_way_.end());
  }
  return from_seconds(p_.clock_offset);
}

void Subscribe::poll_time_socket(std::int64_t now) {
  if (!time_) return;
  zmq::message_t m;
  while (time_->recv(m, zmq::recv_flags::dontwait)) {
    std::int64_t t1, t2, t3;
    if (wire::decode_sync_reply(m.data(), m.size(), t1, t2, t3)) {
      sync_.add(t1, t2, t3, monotonic_ns());
      count("clock_sync_replies");
    }
  }
  if (now >= next_sync_) {
    const std::string req = wire::encode_sync_request(monotonic_ns());
    (void)time_->send(zmq::buffer(req), zmq::send_flags::dontwait);
    next_sync_ = now + static_cast<std::int64_t>(p_.sync_period * 1e9);
  }
}

void Subscribe::emit_diagnostics(OutputSet& out, std::int64_t now, const std::string& message) {
  msg::Diagnostics d;
  d.source = ctx_->node_id();
  d.level = link_up_ ? msg::Diagnostics::Level::kOk : msg::Diagnostics::Level::kWarn;
  d.message = message;
  for (const auto& [k, v] : totals_) d.values[k] = static_cast<double>(v);
  d.values["link_up"] = link_up_ ? 1.0 : 0.0;
  d.values["seconds_since_rx"] = (now - last_rx_) * 1e-9;
  d.values["clock_offset_s"] = to_seconds(applied_offset_ns());
  if (sync_.valid()) d.values["clock_sync_delay_s"] = to_seconds(sync_.delay_ns());
  // Live: this machine's clock (what live cameras stamp with); replay: the last packet's stamp.
  out.emit(kDiagnostics, live_ ? now : last_stamp_, std::move(d));
}

Subscribe::Event Subscribe::on_frame(const zmq::message_t& m, std::int64_t now, OutputSet& out) {
  wire::FrameHeader h;
  Packet packet;
  std::string error;
  if (!wire::decode_frame(m.data(), m.size(), h, packet, error)) {
    if (totals_["decode_errors"] < 5) ctx_->warning("undecodable frame dropped: " + error);
    count("decode_errors");
    return Event::kNone;
  }
  last_rx_ = now;
  one_way_.push_back(now - h.send_ns);
  if (one_way_.size() > kOneWayWindow) one_way_.pop_front();
  if (h.session != session_) {
    if (session_ != 0) {
      count("publisher_restarts");
      ctx_->info("publisher restarted (new session)");
    }
    session_ = h.session;
    next_seq_ = h.kind == wire::FrameKind::kData ? h.seq : h.seq + 1;
  }
  // Data frames are numbered 1, 2, ...; heartbeats and the end carry the last number sent.
  const std::uint64_t last = h.kind == wire::FrameKind::kData ? h.seq : h.seq + 1;
  if (last > next_seq_) count("gaps", static_cast<std::int64_t>(last - next_seq_));
  if (h.kind == wire::FrameKind::kData && h.seq < next_seq_) {
    count("out_of_order");
    return Event::kNone;
  }
  next_seq_ = std::max(next_seq_, h.kind == wire::FrameKind::kData ? h.seq + 1 : last);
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
  count("messages");
  const Timestamp stamp = live_ ? h.stamp - applied_offset_ns() : h.stamp;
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
      const Event e = on_frame(m, monotonic_ns(), out);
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
    const std::int64_t now = monotonic_ns();
    if (live_) poll_time_socket(now);
    if (link_up_ && now - last_rx_ > static_cast<std::int64_t>(p_.link_timeout * 1e9)) {
      link_up_ = false;
      count("link_lost");
      ctx_->warning("link to " + p_.endpoint + " lost: nothing received for " +
                    std::to_string(p_.link_timeout) + " s");
      emit_diagnostics(out, now, "link lost");
      return Status::ok();
    }
    if (!live_ && now - last_rx_ > static_cast<std::int64_t>(p_.replay_timeout * 1e9)) {
      return Status::error("nothing received from " + p_.endpoint + " for replay_timeout " +
                           std::to_string(p_.replay_timeout) + " s (is the publisher running?)");
    }
    if (live_ && p_.diagnostics_period > 0 && now >= next_diag_) {
      next_diag_ = now + static_cast<std::int64_t>(p_.diagnostics_period * 1e9);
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
  time_.reset();
  data_.reset();
  zmq_.reset();
  return Status::ok();
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::Subscribe, "io.subscribe")
