// SPDX-License-Identifier: Apache-2.0
// The live view's server and tap (docs/view.md). HTTP and WebSocket by Boost.Beast (Debian
// libboost-dev, BSL-1.0) on one Asio thread of its own.
#include "furrow/view/view.hpp"

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <thread>

#include "furrow/cli_parse.hpp"
#include "furrow/eval/trajectory.hpp"
#include "furrow/messages.hpp"

namespace furrow::view {

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {

std::string num(double v, int precision = 6) {
  if (!std::isfinite(v)) return "null";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", precision, v);
  return buf;
}

std::string secs(Timestamp t) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", to_seconds(t));
  return buf;
}

std::string quote(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += static_cast<char>(c);
    } else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      o += buf;
    } else {
      o += static_cast<char>(c);
    }
  }
  return o + "\"";
}

std::string base64(const std::vector<unsigned char>& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = (in[i] << 16) | (in[i + 1] << 8) | in[i + 2];
    out += k[(v >> 18) & 63], out += k[(v >> 12) & 63], out += k[(v >> 6) & 63], out += k[v & 63];
  }
  if (i + 1 == in.size()) {
    const unsigned v = in[i] << 16;
    out += k[(v >> 18) & 63], out += k[(v >> 12) & 63], out += "==";
  } else if (i + 2 == in.size()) {
    const unsigned v = (in[i] << 16) | (in[i + 1] << 8);
    out += k[(v >> 18) & 63], out += k[(v >> 12) & 63], out += k[(v >> 6) & 63], out += '=';
  }
  return out;
}

struct TrailPoint {
  Timestamp t;
  double x, y, theta, cxx, cxy, cyy;
};
enum FixStatus { kUnknown = 0, kAccepted = 1, kGated = 2, kRejected = 3 };
struct FixPoint {
  Timestamp t;
  double x, y, range, bearing, nis;
  int status;
};
struct BandPoint {
  Timestamp t;
  double mean, lower, upper;
};

// What one browser has been sent of each history list.
struct Cursor {
  std::size_t est = 0, truth = 0, fixes = 0, band = 0;
  std::uint64_t image = 0, stats = 0, status = 0;
  bool info = false;
};

}  // namespace

class WsSession;

struct ViewServer::Impl {
  ViewOptions opt;
  net::io_context io;
  tcp::acceptor acceptor{io};
  net::steady_timer timer{io};
  std::thread thread;
  int port = 0;
  std::atomic<std::size_t> nclients{0};
  std::vector<std::shared_ptr<WsSession>> sessions;  // io thread only

  // The history, appended by the tap (executor threads), read by the io thread.
  mutable std::mutex mu;
  std::vector<TrailPoint> est, truth;
  std::vector<FixPoint> fixes;
  std::vector<BandPoint> band;
  std::optional<Timestamp> last_est, last_truth;  // stamps of the newest trail points
  bool has_pose = false;
  TrailPoint pose{};
  std::deque<FixPoint> pending;  // fixes waiting for the EKF's decision (its diagnostics)
  double accepted = 0, gated = 0, other = 0;  // the EKF's counters, last seen
  double station_x = 0, station_y = 0;
  bool has_station = false;
  std::string info_json = "{}";
  std::string stats_json;
  std::uint64_t stats_seq = 0;
  std::string status_json = "{\"status\":\"running\"}";
  std::uint64_t status_seq = 1;
  // Images: a reference to the newest packet taken (no copy), encoded on the io thread.
  Clock::time_point last_image_wall{};
  Packet image, flow;
  std::uint64_t image_taken = 0, image_encoded = 0;
  std::string image_json;
  std::map<std::string, std::pair<std::int64_t, double>> prev_calls;  // id -> (calls, wall_s)
  // Replay: the whole history, sent as it is.
  std::string replay_json;

  void start_accept();
  void flush();
  void schedule();
  std::string page_message(Cursor& c);
  std::string encode_image();
  void settle_pending(Timestamp before);
  void join(const std::shared_ptr<WsSession>& s);
  void leave(WsSession* s);
};

// One browser on the WebSocket. Lives on the io thread.
class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, ViewServer::Impl& server) : ws_(std::move(socket)), server_(server) {}

  void run(http::request<http::string_body> req) {
    // The page may say how much of the history it already fetched over HTTP.
    const std::string target(req.target());
    auto arg = [&](const char* key) -> std::size_t {
      const std::string k = std::string(key) + "=";
      const auto p = target.find(k);
      if (p == std::string::npos) return 0;
      return static_cast<std::size_t>(std::strtoull(target.c_str() + p + k.size(), nullptr, 10));
    };
    cursor.est = arg("est");
    cursor.truth = arg("truth");
    cursor.fixes = arg("fixes");
    cursor.band = arg("band");
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    req_ = std::move(req);
    ws_.async_accept(req_, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  // Queues a message; a droppable one (an image) is dropped while the browser is behind.
  void send(std::shared_ptr<const std::string> msg, bool droppable) {
    if (closed_) return;
    if (droppable && !queue_.empty()) return;
    if (queue_.size() > 64) {  // stalled: let it go rather than hold the history twice
      closed_ = true;
      beast::error_code ec;
      beast::get_lowest_layer(ws_).socket().close(ec);
      return;
    }
    queue_.push_back(std::move(msg));
    if (queue_.size() == 1) write();
  }
  bool busy() const { return !queue_.empty(); }

  Cursor cursor;

 private:
  void on_accept(beast::error_code ec) {
    if (ec) return;
    server_.join(shared_from_this());
    read();
  }
  void read() {
    ws_.async_read(buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      closed_ = true;
      server_.leave(this);
      return;
    }
    buffer_.consume(buffer_.size());  // the page sends nothing we need
    read();
  }
  void write() {
    ws_.text(true);
    ws_.async_write(net::buffer(*queue_.front()),
                    beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }
  void on_write(beast::error_code ec, std::size_t) {
    if (ec) {
      closed_ = true;
      server_.leave(this);
      return;
    }
    queue_.pop_front();
    if (!queue_.empty()) write();
  }

  websocket::stream<beast::tcp_stream> ws_;
  http::request<http::string_body> req_;
  ViewServer::Impl& server_;
  beast::flat_buffer buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  bool closed_ = false;
};

namespace {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, ViewServer::Impl& server) : stream_(std::move(socket)), server_(server) {}
  void run() { read(); }

 private:
  void read() {
    req_ = {};
    stream_.expires_after(std::chrono::seconds(30));
    http::async_read(stream_, buffer_, req_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) {
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      return;
    }
    if (ec) return;
    if (websocket::is_upgrade(req_)) {
      if (std::string(req_.target()).rfind("/ws", 0) == 0) {
        stream_.expires_never();
        std::make_shared<WsSession>(stream_.release_socket(), server_)->run(std::move(req_));
      }
      return;
    }
    respond();
  }
  void respond() {
    const std::string target(req_.target());
    const std::string path = target.substr(0, target.find('?'));
    auto res = std::make_shared<http::response<http::string_body>>();
    res->version(req_.version());
    res->keep_alive(req_.keep_alive());
    res->set(http::field::server, "furrow-view");
    res->set(http::field::cache_control, "no-store");
    if (req_.method() != http::verb::get && req_.method() != http::verb::head) {
      res->result(http::status::method_not_allowed);
      res->set(http::field::content_type, "text/plain");
      res->body() = "only GET\n";
    } else if (path == "/" || path == "/index.html") {
      res->result(http::status::ok);
      res->set(http::field::content_type, "text/html; charset=utf-8");
      res->body() = page_html();
    } else if (path == "/api/history") {
      res->result(http::status::ok);
      res->set(http::field::content_type, "application/json");
      res->body() = server_.replay_json.empty() ? history() : server_.replay_json;
    } else {
      res->result(http::status::not_found);
      res->set(http::field::content_type, "text/plain");
      res->body() = "not found: " + path + "\n";
    }
    res->prepare_payload();
    if (req_.method() == http::verb::head) res->body().clear();
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, std::size_t) {
      if (ec || !res->keep_alive()) {
        self->stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
        return;
      }
      self->read();
    });
  }
  std::string history();

  beast::tcp_stream stream_;
  ViewServer::Impl& server_;
  beast::flat_buffer buffer_;
  http::request<http::string_body> req_;
};

}  // namespace

void ViewServer::Impl::join(const std::shared_ptr<WsSession>& s) {
  sessions.push_back(s);
  nclients = sessions.size();
}

void ViewServer::Impl::leave(WsSession* s) {
  sessions.erase(std::remove_if(sessions.begin(), sessions.end(),
                                [s](const std::shared_ptr<WsSession>& p) { return p.get() == s; }),
                 sessions.end());
  nclients = sessions.size();
}

void ViewServer::Impl::start_accept() {
  acceptor.async_accept(net::make_strand(io), [this](beast::error_code ec, tcp::socket socket) {
    if (ec == net::error::operation_aborted) return;
    if (!ec) std::make_shared<HttpSession>(std::move(socket), *this)->run();
    start_accept();
  });
}

void ViewServer::Impl::schedule() {
  timer.expires_after(std::chrono::microseconds(static_cast<long>(1e6 / std::max(opt.flush_hz, 0.5))));
  timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    flush();
    schedule();
  });
}

// The pending fixes older than `before` got no decision from an EKF: they go in as they are.
void ViewServer::Impl::settle_pending(Timestamp before) {
  while (!pending.empty() && pending.front().t < before) {
    fixes.push_back(pending.front());
    pending.pop_front();
  }
}

std::string ViewServer::Impl::encode_image() {
  Packet img, fl;
  std::uint64_t seq = 0;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (image_taken == image_encoded) return image_json;
    img = image;
    fl = flow;
    seq = image_taken;
  }
  const auto* frame = img.get_if<msg::ImageFrame>();
  std::string json;
  if (frame && !frame->image.empty()) {
    cv::Mat m = frame->image;
    if (m.depth() != CV_8U) {
      cv::Mat c;
      m.convertTo(c, CV_8U);
      m = c;
    }
    std::vector<unsigned char> jpeg;
    cv::imencode(".jpg", m, jpeg, {cv::IMWRITE_JPEG_QUALITY, 70});
    json = "{\"type\":\"image\",\"t\":" + secs(img.stamp()) + ",\"camera\":" + quote(frame->camera) +
           ",\"w\":" + std::to_string(m.cols) + ",\"h\":" + std::to_string(m.rows) +
           ",\"jpeg\":\"" + base64(jpeg) + "\",\"tracks\":[";
    if (const auto* f = fl.get_if<msg::FlowField>(); f && fl.stamp() == img.stamp()) {
      bool first = true;
      for (const auto& t : f->tracks) {
        json += (first ? "[" : ",[") + num(t.prev.x, 5) + "," + num(t.prev.y, 5) + "," + num(t.cur.x, 5) +
                "," + num(t.cur.y, 5) + "]";
        first = false;
      }
    }
    json += "]}";
  }
  std::lock_guard<std::mutex> lock(mu);
  image_encoded = seq;
  image_json = json;
  return json;
}

// Everything `c` has not been sent yet, as one "delta" message ("" when there is nothing).
std::string ViewServer::Impl::page_message(Cursor& c) {
  std::lock_guard<std::mutex> lock(mu);
  std::string s = "{\"type\":\"delta\"";
  bool any = false;
  if (!c.info) {
    s += ",\"info\":" + info_json;
    c.info = true;
    any = true;
  }
  auto list = [&](const char* key, std::size_t& cur, std::size_t size, auto&& item) {
    if (cur >= size) return;
    s += ",\"";
    s += key;
    s += "\":[";
    for (std::size_t i = cur; i < size; ++i) s += (i > cur ? "," : "") + item(i);
    s += "]";
    cur = size;
    any = true;
  };
  list("est", c.est, est.size(), [&](std::size_t i) {
    const auto& p = est[i];
    return "[" + secs(p.t) + "," + num(p.x) + "," + num(p.y) + "," + num(p.theta) + "," + num(p.cxx, 4) +
           "," + num(p.cxy, 4) + "," + num(p.cyy, 4) + "]";
  });
  list("truth", c.truth, truth.size(), [&](std::size_t i) {
    const auto& p = truth[i];
    return "[" + secs(p.t) + "," + num(p.x) + "," + num(p.y) + "," + num(p.theta) + "]";
  });
  list("fixes", c.fixes, fixes.size(), [&](std::size_t i) {
    const auto& f = fixes[i];
    return "[" + secs(f.t) + "," + num(f.x) + "," + num(f.y) + "," + num(f.range) + "," + num(f.bearing) + "," +
           num(f.nis, 5) + "," + std::to_string(f.status) + "]";
  });
  list("band", c.band, band.size(), [&](std::size_t i) {
    const auto& b = band[i];
    return "[" + secs(b.t) + "," + num(b.mean, 5) + "," + num(b.lower, 5) + "," + num(b.upper, 5) + "]";
  });
  if (any && has_pose) {
    s += ",\"pose\":[" + secs(pose.t) + "," + num(pose.x) + "," + num(pose.y) + "," + num(pose.theta) + "," +
         num(pose.cxx, 4) + "," + num(pose.cxy, 4) + "," + num(pose.cyy, 4) + "]";
  }
  if (has_station) s += ",\"station\":[" + num(station_x) + "," + num(station_y) + "]";
  if (c.stats != stats_seq && !stats_json.empty()) {
    s += ",\"stats\":" + stats_json;
    c.stats = stats_seq;
    any = true;
  }
  if (c.status != status_seq) {
    s += ",\"status\":" + status_json;
    c.status = status_seq;
    any = true;
  }
  s += "}";
  return any ? s : std::string();
}

void ViewServer::Impl::flush() {
  if (sessions.empty()) return;
  std::shared_ptr<const std::string> img;
  const std::uint64_t seq = [&] {
    std::lock_guard<std::mutex> lock(mu);
    return image_taken;
  }();
  for (auto& s : std::vector<std::shared_ptr<WsSession>>(sessions)) {
    if (!replay_json.empty()) {
      // Replay: the whole history once.
      if (!s->cursor.info) {
        s->cursor.info = true;
        s->send(std::make_shared<const std::string>(replay_json), false);
      }
      continue;
    }
    std::string m = page_message(s->cursor);
    if (!m.empty()) s->send(std::make_shared<const std::string>(std::move(m)), false);
    if (s->cursor.image != seq && !s->busy()) {
      if (!img) img = std::make_shared<const std::string>(encode_image());
      if (!img->empty()) s->send(img, true);
      s->cursor.image = seq;
    }
  }
}

std::string HttpSession::history() {
  Cursor c;
  std::string delta = server_.page_message(c);
  std::string image;
  {
    std::lock_guard<std::mutex> lock(server_.mu);
    image = server_.image_json;
  }
  std::string counts;
  {
    std::lock_guard<std::mutex> lock(server_.mu);
    counts = "{\"est\":" + std::to_string(c.est) + ",\"truth\":" + std::to_string(c.truth) +
             ",\"fixes\":" + std::to_string(c.fixes) + ",\"band\":" + std::to_string(c.band) + "}";
  }
  return "{\"type\":\"history\",\"delta\":" + (delta.empty() ? std::string("{}") : delta) +
         ",\"image\":" + (image.empty() ? std::string("null") : image) + ",\"counts\":" + counts + "}";
}

// ---- the tap ---------------------------------------------------------------------------------

namespace {

class TapNode : public Node {
 public:
  struct Params {};
  static constexpr Input<msg::Pose2D> kPose{"pose", "the estimate (trail, covariance ellipse)", true};
  static constexpr Input<msg::Pose2D> kTruth{"truth", "ground truth (trail)", true};
  static constexpr Input<msg::RangeBearing> kFix{"fix", "stereo-station fixes", true};
  static constexpr Input<msg::Scalar> kNis{"nis", "NIS of each judged fix (fusion.ekf.nis)", true};
  static constexpr Input<msg::Diagnostics> kDiagnostics{"diagnostics", "fusion.ekf diagnostics: the gate's decisions, the NIS band", true};
  static constexpr Input<msg::ImageFrame> kImage{"image", "the image the flow was tracked in", true};
  static constexpr Input<msg::FlowField> kFlow{"flow", "tracks drawn over the image", true};
  static void declare(Contract<Params>& c) {
    c.summary("Feeds the live view (furrow run --view): copies what the page shows, off the hot path");
    c.input(kPose);
    c.input(kTruth);
    c.input(kFix);
    c.input(kNis);
    c.input(kDiagnostics);
    c.input(kImage);
    c.input(kFlow);
  }
  explicit TapNode(ViewServer::Impl* s) : s_(s) {}
  // Only ViewServer::tap_type() makes taps (bound to its server).
  explicit TapNode(const Params&) : s_(nullptr) { throw std::logic_error("view.tap needs its server"); }

  Status process(const InputSet& in, OutputSet&) override {
    const Timestamp t = in.stamp();
    ViewServer::Impl& s = *s_;
    if (const auto* p = in.get(kPose)) {
      std::lock_guard<std::mutex> lock(s.mu);
      s.pose = {t, p->x, p->y, p->theta, p->covariance(0, 0), p->covariance(0, 1), p->covariance(1, 1)};
      s.has_pose = true;
      if (!s.last_est || t - *s.last_est >= from_seconds(s.opt.trail_step_s)) {
        s.est.push_back(s.pose);
        s.last_est = t;
      }
    }
    if (const auto* p = in.get(kTruth)) {
      std::lock_guard<std::mutex> lock(s.mu);
      if (!s.last_truth || t - *s.last_truth >= from_seconds(s.opt.trail_step_s)) {
        s.truth.push_back({t, p->x, p->y, p->theta, 0, 0, 0});
        s.last_truth = t;
      }
    }
    if (const auto* f = in.get(kFix); f && f->valid) {
      std::lock_guard<std::mutex> lock(s.mu);
      s.settle_pending(t);
      s.pending.push_back({t, f->world_x, f->world_y, f->range, f->bearing, std::nan(""), kUnknown});
      s.station_x = f->station_x;
      s.station_y = f->station_y;
      s.has_station = true;
    }
    if (const auto* n = in.get(kNis)) {
      std::lock_guard<std::mutex> lock(s.mu);
      for (auto& f : s.pending) {
        if (f.t == t) f.nis = n->value;
      }
    }
    if (const auto* d = in.get(kDiagnostics)) {
      auto value = [&](const char* k) {
        const auto it = d->values.find(k);
        return it == d->values.end() ? std::nan("") : it->second;
      };
      const double acc = value("accepted_fixes"), gat = value("gate_rejected"), oth = value("other_rejected");
      std::lock_guard<std::mutex> lock(s.mu);
      // The EKF's counters moved at this stamp: that is its decision on the fix of this stamp.
      for (auto it = s.pending.begin(); it != s.pending.end(); ++it) {
        if (it->t != t) continue;
        if (acc > s.accepted) it->status = kAccepted;
        else if (gat > s.gated) it->status = kGated;
        else if (oth > s.other) it->status = kRejected;
        s.fixes.push_back(*it);
        s.pending.erase(it);
        break;
      }
      if (std::isfinite(acc)) s.accepted = acc;
      if (std::isfinite(gat)) s.gated = gat;
      if (std::isfinite(oth)) s.other = oth;
      const double mean = value("nis_mean"), lo = value("nis_lower"), hi = value("nis_upper");
      if (std::isfinite(mean) && (s.band.empty() || s.band.back().mean != mean)) {
        s.band.push_back({t, mean, lo, hi});
      }
    }
    // Images at most image_rate_hz per second of wall time: a reference to the immutable packet
    // (no copy), JPEG-encoded on the server's thread only when a browser gets it (or once at the
    // end for OUT/view.json).
    {
      if (const Packet* p = in.packet(kImage)) {
        const auto now = Clock::now();
        std::lock_guard<std::mutex> lock(s.mu);
        if (now - s.last_image_wall >= std::chrono::duration<double>(1.0 / std::max(s.opt.image_rate_hz, 0.1))) {
          s.last_image_wall = now;
          s.image = *p;
          s.flow = Packet();
          ++s.image_taken;
        }
      }
      if (const Packet* p = in.packet(kFlow)) {
        std::lock_guard<std::mutex> lock(s.mu);
        if (!s.image.empty() && p->stamp() == s.image.stamp() && s.flow.empty()) {
          s.flow = *p;
          ++s.image_taken;  // the tracks for that image: send it again with them
        }
      }
    }
    return Status::ok();
  }

  Status close(Context&) override {
    std::lock_guard<std::mutex> lock(s_->mu);
    s_->settle_pending(std::numeric_limits<Timestamp>::max());
    return Status::ok();
  }

 private:
  ViewServer::Impl* s_;
};

}  // namespace

// ---- ViewServer ------------------------------------------------------------------------------

ViewServer::ViewServer(ViewOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->opt = std::move(options);
  beast::error_code ec;
  const auto address = net::ip::make_address(impl_->opt.bind, ec);
  if (ec) throw std::runtime_error("view: bad address '" + impl_->opt.bind + "': " + ec.message());
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(impl_->opt.port));
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    throw std::runtime_error("view: cannot listen on " + impl_->opt.bind + ":" +
                             std::to_string(impl_->opt.port) + ": " + ec.message());
  }
  impl_->port = impl_->acceptor.local_endpoint().port();
  impl_->start_accept();
  impl_->schedule();
  impl_->thread = std::thread([this] { impl_->io.run(); });
}

ViewServer::~ViewServer() {
  // Last messages (the final status) before closing.
  net::post(impl_->io, [this] {
    impl_->flush();
    impl_->timer.cancel();
    beast::error_code ec;
    impl_->acceptor.close(ec);
  });
  // Give browsers a moment to receive the final status, then stop.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  impl_->io.stop();
  if (impl_->thread.joinable()) impl_->thread.join();
}

int ViewServer::port() const { return impl_->port; }
std::string ViewServer::url() const {
  const std::string host = impl_->opt.bind == "0.0.0.0" ? "127.0.0.1" : impl_->opt.bind;
  return "http://" + (host.find(':') != std::string::npos ? "[" + host + "]" : host) + ":" +
         std::to_string(impl_->port) + "/";
}
std::size_t ViewServer::clients() const { return impl_->nclients.load(); }

NodeTypeInfo ViewServer::tap_type() {
  NodeTypeInfo t = make_node_type<TapNode>("view.tap");
  Impl* impl = impl_.get();
  t.create = [impl](const void*) -> std::unique_ptr<Node> { return std::make_unique<TapNode>(impl); };
  return t;
}

void ViewServer::set_info(const std::string& graph_name, const std::string& graph_file, const std::string& mode) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->info_json = "{\"graph\":" + quote(graph_name) + ",\"file\":" + quote(graph_file) +
                     ",\"mode\":" + quote(mode) + ",\"replay\":false}";
}

void ViewServer::on_progress(const RunResult& r) {
  std::string s = "{\"wall_s\":" + num(r.wall_s) + ",\"nodes\":[";
  bool first = true;
  std::lock_guard<std::mutex> lock(impl_->mu);
  for (const auto& n : r.nodes) {
    auto& prev = impl_->prev_calls[n.id];
    const double dt = r.wall_s - prev.second;
    const double rate = dt > 0 ? static_cast<double>(n.calls - prev.first) / dt : 0.0;
    prev = {n.calls, r.wall_s};
    s += (first ? "[" : ",[") + quote(n.id) + "," + quote(n.type) + "," + std::to_string(n.calls) + "," +
         num(rate, 4) + "," + num(n.p50_us, 4) + "," + num(n.p99_us, 4) + "]";
    first = false;
  }
  s += "]}";
  impl_->stats_json = std::move(s);
  ++impl_->stats_seq;
}

void ViewServer::finish(const RunResult& r) {
  // Whole-run latencies (p50/p99 over every call) and the mean rate.
  std::string s = "{\"wall_s\":" + num(r.wall_s) + ",\"final\":true,\"nodes\":[";
  bool first = true;
  for (const auto& n : r.nodes) {
    const double rate = r.wall_s > 0 ? static_cast<double>(n.calls) / r.wall_s : 0.0;
    s += (first ? "[" : ",[") + quote(n.id) + "," + quote(n.type) + "," + std::to_string(n.calls) + "," +
         num(rate, 4) + "," + num(n.p50_us, 4) + "," + num(n.p99_us, 4) + "]";
    first = false;
  }
  s += "]}";
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->settle_pending(std::numeric_limits<Timestamp>::max());
  impl_->stats_json = std::move(s);
  ++impl_->stats_seq;
  impl_->status_json = r.status.is_error()
                           ? "{\"status\":\"failed\",\"error\":" + quote(r.status.message()) + "}"
                           : std::string(r.stopped_by_signal ? "{\"status\":\"stopped\"}" : "{\"status\":\"finished\"}");
  ++impl_->status_seq;
}

std::string ViewServer::history_json() const {
  Cursor c;
  std::string delta = impl_->page_message(c);
  const std::string image = impl_->encode_image();
  return "{\"type\":\"history\",\"delta\":" + (delta.empty() ? std::string("{}") : delta) +
         ",\"image\":" + (image.empty() ? std::string("null") : image) + "}";
}

void ViewServer::load_history_json(std::string json) {
  // Marked as a replay, so the page does not wait for live updates.
  const std::string head = "{\"type\":\"history\"";
  if (json.rfind(head, 0) == 0) json.insert(head.size(), ",\"replay\":true");
  net::post(impl_->io, [this, j = std::move(json)]() mutable { impl_->replay_json = std::move(j); });
}

}  // namespace furrow::view

// ---- replay of a finished run ------------------------------------------------------------------

namespace furrow::view {

namespace {

std::vector<std::vector<std::string>> read_csv(const std::filesystem::path& file) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(file);
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      header = false;
      continue;
    }
    std::vector<std::string> row;
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) row.push_back(cell);
    if (!row.empty()) rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace

std::string history_of_folder(const std::string& out_dir, const std::string& dataset_dir) {
  namespace fs = std::filesystem;
  const fs::path out(out_dir);
  if (!fs::is_directory(out)) throw std::runtime_error("no such folder: " + out_dir);
  if (fs::exists(out / "view.json")) {
    std::ifstream in(out / "view.json");
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  // Rebuilt from the files a graph writes: coarser (no covariance, no images, decisions taken
  // from the NIS with the chi-square 95 % threshold of 2 dof), but any finished run replays.
  ViewServer::Impl h;
  const auto step = from_seconds(h.opt.trail_step_s);
  auto read_trail = [&](const fs::path& file, std::vector<TrailPoint>& to) {
    const eval::Trajectory t = eval::read_tum(file);
    std::optional<Timestamp> last;
    for (const auto& p : t) {
      if (last && p.t_ns - *last < step) continue;
      to.push_back({p.t_ns, p.x, p.y, p.yaw, 0, 0, 0});
      last = p.t_ns;
    }
  };
  if (!fs::exists(out / "trajectory.tum")) {
    throw std::runtime_error(out_dir + " has neither view.json (a run with --view) nor trajectory.tum");
  }
  read_trail(out / "trajectory.tum", h.est);
  if (!h.est.empty()) {
    h.pose = h.est.back();
    h.has_pose = true;
  }
  if (!dataset_dir.empty()) {
    const fs::path gt = fs::path(dataset_dir) / "groundtruth.tum";
    if (!fs::exists(gt)) throw std::runtime_error("no ground truth: " + gt.string());
    read_trail(gt, h.truth);
  }
  const double threshold = -2.0 * std::log(1.0 - 0.95);  // chi-square, 2 dof
  std::map<Timestamp, double> nis;
  if (fs::exists(out / "nis.csv")) {
    for (const auto& r : read_csv(out / "nis.csv")) {
      if (r.size() >= 3) nis[std::stoll(r[0])] = std::stod(r[2]);
    }
  }
  if (fs::exists(out / "stereo_fixes.csv")) {
    for (const auto& r : read_csv(out / "stereo_fixes.csv")) {
      if (r.size() < 5 || r[1] != "Pose2D") continue;
      FixPoint f{std::stoll(r[0]), std::stod(r[2]), std::stod(r[3]), std::nan(""), std::nan(""), std::nan(""), kUnknown};
      if (const auto it = nis.find(f.t); it != nis.end()) {
        f.nis = it->second;
        f.status = f.nis <= threshold ? kAccepted : kGated;
      }
      h.fixes.push_back(f);
    }
  }
  h.info_json = "{\"graph\":" + quote(out.filename().string()) + ",\"file\":" + quote(out_dir) +
                ",\"mode\":\"replay\",\"replay\":true,\"note\":" +
                quote("rebuilt from " + out_dir +
                      " (no view.json): fixes judged from nis.csv against the chi-square 95 % "
                      "threshold; no covariance, no images") +
                "}";
  h.status_json = "{\"status\":\"finished\"}";
  Cursor c;
  return "{\"type\":\"history\",\"delta\":" + h.page_message(c) + ",\"image\":null}";
}

int run_view_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string folder, dataset;
  ViewOptions opt;
  cli::App app(
      "furrow view",
      "usage: furrow view OUT [--dataset DIR] [--port P] [--bind ADDR]\n\n"
      "Serves the live view's page for a finished run's output folder (docs/view.md): OUT/view.json\n"
      "when the run had --view, else rebuilt from OUT/trajectory.tum, nis.csv and stereo_fixes.csv\n"
      "(with --dataset, the dataset's groundtruth.tum as the true trail). Open the printed address\n"
      "in a browser; Ctrl-C stops.");
  app.add_option("OUT", folder, "the run's output folder")->required();
  app.add_option("--dataset", dataset, "the run's dataset (true trail) when OUT has no view.json")
      ->type_name("DIR");
  app.add_option("--port", opt.port, "TCP port (0: any free port, printed)")
      ->type_name("P")
      ->check(CLI::Range(0, 65535));
  app.add_option("--bind", opt.bind, "address to listen on (loopback only by default)")
      ->type_name("ADDR");
  if (const auto done = cli::parse(app, args, out, err, " (one output folder only)")) return *done;
  std::string history;
  try {
    history = history_of_folder(folder, dataset);
  } catch (const std::exception& e) {
    err << "furrow view: " << e.what() << "\n";
    return 1;
  }
  // Ctrl-C / SIGTERM are waited for, not handled asynchronously.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  try {
    ViewServer server(opt);
    server.load_history_json(std::move(history));
    out << "furrow view: serving " << folder << " at " << server.url() << " (Ctrl-C to stop)" << std::endl;
    int sig = 0;
    sigwait(&set, &sig);
  } catch (const std::exception& e) {
    err << "furrow " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace furrow::view
