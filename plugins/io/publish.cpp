// SPDX-License-Identifier: Apache-2.0
#include "io/publish.hpp"

#include <chrono>
#include <random>

#include "furrow/plugin.hpp"
#include "io/wire.hpp"

namespace furrow::io {

namespace {
int to_ms(double s) { return static_cast<int>(s * 1e3 + 0.5); }
}  // namespace

void Publish::declare(Contract<Params>& c) {
  c.summary("Sends any packets to io.subscribe nodes of other graphs over ZeroMQ (docs/network.md)")
      .thesis("7.1")
      .description(
          "One frame per packet: message type name, exact int64 ns stamp, sequence number and "
          "payload (little-endian wire format, io/wire.hpp). Heartbeats every heartbeat_period "
          "let subscribers detect a lost link; close() sends end-of-stream. A second socket "
          "answers NTP-style clock-sync requests with CLOCK_MONOTONIC. Replay mode is lossless "
          "(a full queue makes process() wait); live mode drops and counts instead of waiting. "
          "A packet type without a wire codec fails at its first packet. Binds loopback unless "
          "given an interface or address (every interface only with bind_all_interfaces); an "
          "endpoint reaching other machines is encrypted and authenticated with ZeroMQ CURVE "
          "(curve_key, curve_clients; keys from furrow-keygen).")
      .example(
          "- id: publish\n  type: io.publish\n  params: {endpoint: \"tcp://wlan0:5560\", "
          "time_endpoint: \"tcp://wlan0:5561\", curve_key: /etc/furrow/keys/station.key, "
          "curve_clients: /etc/furrow/keys/tractor.pub}\n  inputs: {in: range.range}");
  c.input(kIn);
  c.param(&Params::endpoint, "endpoint",
          "ZeroMQ address to bind: tcp://127.0.0.1:5560 (loopback), tcp://wlan0:5560 (one "
          "interface), tcp://192.168.1.20:5560, ipc:///tmp/x; a port of * picks a free one");
  c.param(&Params::time_endpoint, "time_endpoint",
          "address to bind the clock-sync server to; empty = no clock sync");
  c.param(&Params::bind_all_interfaces, "bind_all_interfaces",
          "allow an endpoint that binds every network interface (tcp://*:5560, 0.0.0.0)");
  c.param(&Params::security, "security",
          "auto: CURVE when an endpoint reaches other machines (not ipc://, not loopback), none "
          "otherwise; curve: always; none: never (traffic in the clear, any subscriber)")
      .choices({"auto", "curve", "none"});
  c.param(&Params::curve_key, "curve_key",
          "CURVE: this publisher's key pair (NAME.key from furrow-keygen, mode 0600)");
  c.param(&Params::curve_clients, "curve_clients",
          "CURVE: the public keys of the subscribers admitted (a NAME.pub file, or a folder of "
          "them); `any` admits every subscriber that knows our public key");
  c.param(&Params::heartbeat_period, "heartbeat_period",
          "heartbeat interval (subscribers' link_timeout should be several of these)")
      .unit("s")
      .range(0.01, 10);
  c.param(&Params::wait_subscribers, "wait_subscribers",
          "the first packet (or close()) waits until this many subscribers have connected (no "
          "packet is sent before the tractor listens); 0 = do not wait")
      .range(0, 64);
  c.param(&Params::wait_timeout, "wait_timeout",
          "fail if the subscribers have not connected by then")
      .unit("s")
      .range(0, 3600);
  c.param(&Params::high_water_mark, "high_water_mark",
          "frames queued per subscriber before replay waits / live drops")
      .range(1, 1000000);
  c.param(&Params::linger, "linger", "close() waits at most this long to deliver what is queued")
      .unit("s")
      .range(0, 600);
}

Publish::~Publish() { stop_threads(); }

Status Publish::open(Context& ctx) {
  ctx_ = &ctx;
  std::random_device rd;
  session_ = (static_cast<std::uint64_t>(rd()) << 32) ^ rd() ^
             static_cast<std::uint64_t>(monotonic_ns());
  if (session_ == 0) session_ = 1;
  seq_ = 0;
  subscribers_ = 0;
  waited_ = false;
  quit_ = false;
  for (const auto& [name, ep] : {std::pair<const char*, const std::string&>{"endpoint", p_.endpoint},
                                 {"time_endpoint", p_.time_endpoint}}) {
    if (!p_.bind_all_interfaces && net::binds_every_interface(ep)) {
      return Status::error("parameter " + std::string(name) + ": '" + ep +
                           "' binds every network interface; name one (tcp://wlan0:5560, "
                           "tcp://192.168.1.20:5560), use loopback (tcp://127.0.0.1:5560), or set "
                           "bind_all_interfaces: true");
    }
  }
  curve_ = p_.security == "curve" ||
           (p_.security == "auto" && (!net::is_local_endpoint(p_.endpoint) ||
                                      (!p_.time_endpoint.empty() &&
                                       !net::is_local_endpoint(p_.time_endpoint))));
  net::CurveKeys keys;
  std::vector<std::string> clients;
  if (curve_) {
    if (!net::curve_available()) {
      return Status::error("security: this libzmq has no CURVE support (zmq_has(\"curve\"))");
    }
    if (p_.curve_key.empty()) {
      return Status::error(
          "parameter curve_key: endpoint '" + p_.endpoint +
          "' reaches other machines, so the link is encrypted and authenticated (security: " +
          p_.security + "): give this publisher's key file (furrow-keygen NAME writes NAME.key, "
          "docs/deploy.md), or security: none to send in the clear to anyone");
    }
    std::string error;
    if (!net::read_key_file(ctx.resolve_path(p_.curve_key).string(), true, &keys, &error)) {
      return Status::error("parameter curve_key: " + error);
    }
    if (p_.curve_clients.empty()) {
      return Status::error(
          "parameter curve_clients: name the public keys of the subscribers to admit (the "
          "tractor's NAME.pub from furrow-keygen, or a folder of them), or `any`");
    }
    if (p_.curve_clients != "any" &&
        !net::read_authorized_keys(ctx.resolve_path(p_.curve_clients).string(), &clients, &error)) {
      return Status::error("parameter curve_clients: " + error);
    }
  }
  try {
    zmq_.emplace(1);
    // Before any socket accepts a connection: ZeroMQ asks this handler about every CURVE client.
    if (curve_ && p_.curve_clients != "any") zap_ = std::make_unique<net::ZapHandler>(*zmq_, clients);
    data_.emplace(*zmq_, zmq::socket_type::xpub);
    data_->set(zmq::sockopt::sndhwm, static_cast<int>(p_.high_water_mark));
    data_->set(zmq::sockopt::xpub_nodrop, 1);   // a full queue is EAGAIN, never a silent drop
    data_->set(zmq::sockopt::xpub_verbose, 1);  // every subscriber's subscription is seen
    data_->set(zmq::sockopt::linger, to_ms(p_.linger));
    // Subscribers only send subscriptions (one byte and a topic; ours is empty).
    data_->set(zmq::sockopt::maxmsgsize, static_cast<std::int64_t>(net::kMinMessageBound));
    if (curve_) {
      data_->set(zmq::sockopt::curve_server, 1);
      data_->set(zmq::sockopt::curve_secretkey, keys.secret_key);
      data_->set(zmq::sockopt::zap_domain, std::string("furrow"));
    }
    data_->bind(p_.endpoint);
    bound_ = data_->get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    return Status::error("endpoint '" + p_.endpoint + "': cannot bind: " + e.what());
  }
  if (!p_.time_endpoint.empty()) {
    try {
      time_.emplace(*zmq_, zmq::socket_type::router);
      time_->set(zmq::sockopt::linger, 0);
      time_->set(zmq::sockopt::maxmsgsize, static_cast<std::int64_t>(net::kMinMessageBound));
      if (curve_) {
        time_->set(zmq::sockopt::curve_server, 1);
        time_->set(zmq::sockopt::curve_secretkey, keys.secret_key);
        time_->set(zmq::sockopt::zap_domain, std::string("furrow"));
      }
      time_->bind(p_.time_endpoint);
      bound_time_ = time_->get(zmq::sockopt::last_endpoint);
    } catch (const zmq::error_t& e) {
      return Status::error("time_endpoint '" + p_.time_endpoint + "': cannot bind: " + e.what());
    }
    time_server_ = std::thread([this] { time_server_loop(); });
  }
  if (curve_) {
    ctx.info("CURVE on " + bound_ + ": " +
             (zap_ ? std::to_string(clients.size()) + " subscriber key(s) admitted"
                   : std::string("any subscriber with our public key")));
  }
  heartbeat_ = std::thread([this] { heartbeat_loop(); });
  return Status::ok();
}

void Publish::report_clients() {
  if (!zap_) return;
  for (const std::string& r : zap_->take_rejections()) {
    ctx_->warning("refused a subscriber from " + r + ": its key is not in curve_clients");
  }
}

// Waits (once) until `wait_subscribers` subscribers have connected: at the first packet, or at
// close() when no packet came, so that the end-of-stream frame reaches them too.
Status Publish::wait_for_subscribers() {
  if (waited_ || p_.wait_subscribers == 0) return Status::ok();
  waited_ = true;
  ctx_->info("waiting for " + std::to_string(p_.wait_subscribers) + " subscriber(s) on " + bound_);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(p_.wait_timeout);
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      read_subscriptions();
      if (subscribers_ >= p_.wait_subscribers) return Status::ok();
    }
    if (ctx_->stop_requested()) return Status::ok();
    if (std::chrono::steady_clock::now() > deadline) {
      return Status::error("wait_subscribers: " + std::to_string(p_.wait_subscribers) +
                           " subscriber(s) expected on " + bound_ + ", " +
                           std::to_string(subscribers_) + " connected within wait_timeout " +
                           std::to_string(p_.wait_timeout) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// Subscription messages (1 = subscribe, 0 = unsubscribe, then the topic) tell who listens.
void Publish::read_subscriptions() {
  zmq::message_t m;
  while (data_->recv(m, zmq::recv_flags::dontwait)) {
    if (m.size() >= 1 && static_cast<const unsigned char*>(m.data())[0] == 1) ++subscribers_;
  }
}

std::string Publish::control_frame(wire::FrameKind kind) const {
  wire::FrameHeader h;
  h.kind = kind;
  h.session = session_;
  h.seq = seq_.load();  // the last data frame sent
  h.send_ns = monotonic_ns();
  return wire::encode_control(h);
}

void Publish::heartbeat_loop() {
  const auto period = std::chrono::duration<double>(p_.heartbeat_period);
  std::unique_lock<std::mutex> lock(mu_);
  while (!quit_) {
    read_subscriptions();
    const std::string frame = control_frame(wire::FrameKind::kHeartbeat);
    // Never waits: a queue full of data frames tells the subscriber just as well that we live.
    (void)data_->send(zmq::buffer(frame), zmq::send_flags::dontwait);
    cv_.wait_for(lock, period, [this] { return quit_.load(); });
  }
}

void Publish::time_server_loop() {
  while (!quit_) {
    zmq::pollitem_t item{static_cast<void*>(*time_), 0, ZMQ_POLLIN, 0};
    try {
      if (zmq::poll(&item, 1, std::chrono::milliseconds(50)) <= 0) continue;
      const std::int64_t t2 = monotonic_ns();
      zmq::message_t id, body;
      if (!time_->recv(id, zmq::recv_flags::dontwait)) continue;
      if (!id.more() || !time_->recv(body, zmq::recv_flags::dontwait)) continue;
      while (body.more()) {  // a stray multi-part message: discard the rest
        zmq::message_t rest;
        if (!time_->recv(rest, zmq::recv_flags::dontwait)) break;
        body = std::move(rest);
      }
      std::int64_t t1 = 0;
      if (!wire::decode_sync_request(body.data(), body.size(), t1)) continue;
      const std::string reply = wire::encode_sync_reply(t1, t2, monotonic_ns());
      (void)time_->send(id, zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      (void)time_->send(zmq::buffer(reply), zmq::send_flags::dontwait);
    } catch (const zmq::error_t&) {
      // EINTR (a signal) or the context closing: look at quit_ again.
    }
  }
}

Status Publish::process(const InputSet& in, OutputSet&) {
  report_clients();
  const Packet* p = in.packet(kIn);
  if (!p) return Status::ok();
  if (Status st = wait_for_subscribers(); !st.is_ok()) return st;
  wire::FrameHeader h;
  h.session = session_;
  h.seq = seq_.load() + 1;
  h.send_ns = monotonic_ns();
  auto frame = std::make_unique<std::string>();
  std::string error;
  if (!wire::encode_data(*p, h, *frame, error)) {
    return Status::error(error + "; io.publish sends only types with a codec");
  }
  const std::size_t bytes = frame->size();
  // Zero copy: ZeroMQ frees the string once it is sent.
  std::string* raw = frame.release();
  zmq::message_t m(raw->data(), raw->size(),
                   [](void*, void* hint) { delete static_cast<std::string*>(hint); }, raw);
  const bool live = ctx_->mode() == RunMode::kLive;
  for (;;) {
    {
      // seq_ (what heartbeats announce as sent) advances with the frame entering the queue, so
      // no heartbeat can claim a frame still waiting here; a dropped frame advances it too, and
      // the subscriber sees the hole.
      std::lock_guard<std::mutex> lock(mu_);
      const bool sent = data_->send(m, zmq::send_flags::dontwait).has_value();
      if (sent || live) seq_ = h.seq;
      if (sent) break;
    }
    if (live) {
      ctx_->count("dropped_queue_full");
      return Status::ok();
    }
    if (ctx_->stop_requested()) {
      ctx_->count("dropped_at_stop");
      return Status::ok();
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  ctx_->count("messages");
  ctx_->count("bytes", static_cast<std::int64_t>(bytes));
  return Status::ok();
}

void Publish::stop_threads() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    quit_ = true;
  }
  cv_.notify_all();
  if (heartbeat_.joinable()) heartbeat_.join();
  if (time_server_.joinable()) time_server_.join();
}

Status Publish::close(Context& ctx) {
  Status waited = data_ ? wait_for_subscribers() : Status::ok();
  stop_threads();
  if (data_) {
    const std::string frame = control_frame(wire::FrameKind::kEnd);
    // Behind the data in the queue; the socket's linger gives it time to go out.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(p_.linger);
    while (!data_->send(zmq::buffer(frame), zmq::send_flags::dontwait)) {
      if (std::chrono::steady_clock::now() > deadline) {
        ctx.warning("end-of-stream frame not sent within linger " + std::to_string(p_.linger) + " s");
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::lock_guard<std::mutex> lock(mu_);
    read_subscriptions();
    ctx.count("subscribers_seen", subscribers_);
  }
  report_clients();
  if (zap_) {
    ctx.count("clients_accepted", zap_->accepted());
    ctx.count("clients_rejected", zap_->rejected());
  }
  time_.reset();
  data_.reset();
  zap_.reset();
  zmq_.reset();  // waits up to `linger` for queued frames to leave
  return waited;
}

}  // namespace furrow::io

FURROW_REGISTER_NODE(furrow::io::Publish, "io.publish")
