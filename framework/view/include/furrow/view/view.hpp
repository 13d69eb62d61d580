// SPDX-License-Identifier: Apache-2.0
#pragma once
// The live view (docs/view.md): a page served over HTTP + WebSocket (Boost.Beast) that shows a
// running graph, or replays a finished run's output folder.
//
// How it stays off the hot path: the graph gets one extra sink, `view.tap`, wired by add_taps()
// to what the page shows. Its process() copies a few numbers (decimated poses, fixes, NIS) into
// the history under a mutex, and for images only keeps a reference to the immutable packet, at
// most image_rate_hz times per second of wall time and only while a browser is connected. The
// server's own thread turns the history into JSON and encodes the images, 4 times a second;
// a client that does not keep up gets images dropped, never the graph slowed down.
//
// Thread safety: every public member may be called from any thread.
#include <cstdint>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/node.hpp"

namespace furrow::view {

struct ViewOptions {
  std::string bind = "127.0.0.1";  // loopback unless told otherwise
  int port = 8080;                 // 0: any free port (see ViewServer::port())
  // The browser's work is the largest cost when it runs on the same small computer: few images,
  // few messages (docs/view.md, performance.md).
  double image_rate_hz = 2.0;      // downward images sent per second of wall time, at most
  double trail_step_s = 0.05;      // one trail point per this much dataset time
  double flush_hz = 4.0;           // messages to each browser per second
};

class ViewServer {
 public:
  // Binds and starts serving. Throws std::runtime_error naming the address when it cannot.
  explicit ViewServer(ViewOptions options);
  ~ViewServer();
  ViewServer(const ViewServer&) = delete;
  ViewServer& operator=(const ViewServer&) = delete;

  int port() const;
  std::string url() const;
  std::size_t clients() const;

  // The `view.tap` node type, feeding this server (register it in the graph's registry).
  NodeTypeInfo tap_type();
  // What the page's header says about the run.
  void set_info(const std::string& graph_name, const std::string& graph_file, const std::string& mode);
  // RunOptions::on_progress: node rates and latencies for the page.
  void on_progress(const RunResult& progress);
  // The run ended: final stats and status for the page.
  void finish(const RunResult& result);
  // The whole history as one JSON message (what `furrow view OUT` replays).
  std::string history_json() const;
  // Replay: serve this history (a history_json() text) to every browser that connects.
  void load_history_json(std::string json);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Adds a `view.tap` node to a copy of `graph`'s spec, wired to what the page shows: the pose
// written to ${out}/trajectory.tum (else a fusion.ekf or vo.odometry pose), the dataset's ground
// truth, the stereo fixes, the EKF's NIS and diagnostics, and the image and flow of the first
// vo.klt node. Returns the spec and, in `chosen`, one line per tapped port ("pose <- ekf.pose").
GraphSpec add_taps(const ValidatedGraph& graph, std::vector<std::string>* chosen = nullptr);

// A finished run's output folder as a history_json() text: OUT/view.json if the run had --view,
// else rebuilt from trajectory.tum, nis.csv, stereo_fixes.csv and the dataset's groundtruth.tum.
// Throws std::runtime_error naming what is missing.
std::string history_of_folder(const std::string& out_dir, const std::string& dataset_dir);

// `furrow view OUT [--dataset DIR] [--port P] [--bind ADDR]`: replays a finished run.
int run_view_cli(const std::vector<std::string>& args, std::ostream& out, std::ostream& err);

// The page (HTML with its script and style inline: no network needed).
const std::string& page_html();

}  // namespace furrow::view
