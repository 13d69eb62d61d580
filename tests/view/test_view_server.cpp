// SPDX-License-Identifier: Apache-2.0
// The live view's server: HTTP routes, the WebSocket stream a browser gets, and the tap's
// reading of the EKF's decisions. A Beast client on loopback plays the browser; every wait is for
// a message, bounded only as a guard against a hang.
#include <gtest/gtest.h>

#include <boost/asio.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <string>

#include "furrow/messages.hpp"
#include "furrow/testing.hpp"
#include "furrow/view/view.hpp"

namespace net = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = net::ip::tcp;

namespace {

http::response<http::string_body> get(int port, const std::string& target) {
  net::io_context io;
  tcp::socket socket(io);
  socket.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)));
  http::request<http::string_body> req{http::verb::get, target, 11};
  req.set(http::field::host, "127.0.0.1");
  http::write(socket, req);
  beast::flat_buffer buffer;
  http::response<http::string_body> res;
  http::read(socket, buffer, res);
  return res;
}

furrow::msg::Diagnostics ekf_diagnostics(double accepted, double gated) {
  furrow::msg::Diagnostics d;
  d.source = "ekf";
  d.values = {{"accepted_fixes", accepted}, {"gate_rejected", gated}, {"other_rejected", 0.0},
              {"nis_mean", 1.5}, {"nis_lower", 0.8}, {"nis_upper", 3.0}};
  return d;
}

furrow::msg::RangeBearing fix(double x, double y) {
  furrow::msg::RangeBearing f;
  f.valid = true;
  f.world_x = x;
  f.world_y = y;
  f.range = std::hypot(x, y);
  f.bearing = std::atan2(y, x);
  return f;
}

}  // namespace

TEST(ViewServer, ServesThePageAndTheHistoryOnLoopback) {
  furrow::view::ViewOptions o;
  o.port = 0;
  furrow::view::ViewServer server(o);
  EXPECT_GT(server.port(), 0);
  EXPECT_EQ(server.url().rfind("http://127.0.0.1:", 0), 0u);
  auto page = get(server.port(), "/");
  EXPECT_EQ(page.result(), http::status::ok);
  EXPECT_NE(page.body().find("<canvas id=\"field\""), std::string::npos);
  EXPECT_EQ(page.body().find("http://"), std::string::npos) << "the page must load nothing from the network";
  auto history = get(server.port(), "/api/history");
  EXPECT_EQ(history.result(), http::status::ok);
  EXPECT_NE(history.body().find("\"counts\":{\"est\":0"), std::string::npos) << history.body();
  EXPECT_EQ(get(server.port(), "/etc/passwd").result(), http::status::not_found);
}

TEST(ViewServer, ABusyPortIsAClearError) {
  furrow::view::ViewOptions o;
  o.port = 0;
  furrow::view::ViewServer first(o);
  o.port = first.port();
  try {
    furrow::view::ViewServer second(o);
    FAIL() << "bound a port already in use";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot listen on 127.0.0.1:" + std::to_string(o.port)),
              std::string::npos)
        << e.what();
  }
}

TEST(ViewServer, ABrowserGetsTheTrailAndTheGateDecisionsOverTheWebSocket) {
  furrow::view::ViewOptions o;
  o.port = 0;
  o.trail_step_s = 0.0;
  furrow::view::ViewServer server(o);
  server.set_info("test_graph", "test.yaml", "replay");

  net::io_context io;
  websocket::stream<tcp::socket> ws(io);
  ws.next_layer().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"),
                                        static_cast<unsigned short>(server.port())));
  ws.handshake("127.0.0.1", "/ws");

  // The tap as the executor drives it: poses, then a fix the EKF accepts, then one it gates.
  const furrow::NodeTypeInfo tap = server.tap_type();
  furrow::testing::HarnessBase h(tap, "");
  ASSERT_TRUE(h.open());
  furrow::msg::Pose2D p;
  p.covariance = Eigen::Vector3d(0.01, 0.02, 0.001).asDiagonal();
  for (int k = 0; k < 5; ++k) {
    p.x = 0.1 * k;
    h.push("pose", furrow::Packet::make(k * 100'000'000LL, p));
  }
  h.push("fix", furrow::Packet::make(200'000'000LL, fix(0.2, 0.0)));
  h.push("nis", furrow::Packet::make(200'000'000LL, furrow::msg::Scalar{1.2}));
  h.push("diagnostics", furrow::Packet::make(200'000'000LL, ekf_diagnostics(1, 0)));
  h.push("fix", furrow::Packet::make(300'000'000LL, fix(5.0, 5.0)));
  h.push("nis", furrow::Packet::make(300'000'000LL, furrow::msg::Scalar{40.0}));
  h.push("diagnostics", furrow::Packet::make(300'000'000LL, ekf_diagnostics(1, 1)));
  ASSERT_TRUE(h.run());
  ASSERT_TRUE(h.close());

  std::string all;
  beast::flat_buffer buffer;
  // Messages come 4 times a second; everything pushed arrives within a few of them.
  for (int i = 0; i < 200 && all.find("\"fixes\"") == std::string::npos; ++i) {
    ws.read(buffer);
    all += beast::buffers_to_string(buffer.data());
    buffer.consume(buffer.size());
  }
  EXPECT_NE(all.find("\"graph\":\"test_graph\""), std::string::npos);
  EXPECT_NE(all.find("\"est\":[[0.000,0,0,0,0.01,0,0.02]"), std::string::npos) << all;
  // [t, x, y, range, bearing, nis, status]: 1 accepted, 2 gated.
  EXPECT_NE(all.find("[0.200,0.2,0,0.2,0,1.2,1]"), std::string::npos) << all;
  EXPECT_NE(all.find(",40,2]"), std::string::npos) << all;
  EXPECT_NE(all.find("\"band\":[[0.200,1.5,0.8,3]"), std::string::npos) << all;
  EXPECT_EQ(server.clients(), 1u);

  furrow::RunResult done;
  server.finish(done);
  for (int i = 0; i < 200 && all.find("\"finished\"") == std::string::npos; ++i) {
    ws.read(buffer);
    all += beast::buffers_to_string(buffer.data());
    buffer.consume(buffer.size());
  }
  EXPECT_NE(all.find("{\"status\":\"finished\"}"), std::string::npos);
  // What `furrow view` replays holds the same.
  const std::string history = server.history_json();
  EXPECT_NE(history.find("[0.200,0.2,0,0.2,0,1.2,1]"), std::string::npos) << history;
}
