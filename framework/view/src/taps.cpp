// SPDX-License-Identifier: Apache-2.0
// Which ports of a graph the live view taps (docs/view.md): chosen from the graph's structure,
// so `furrow run G --view PORT` needs no edit of G.
#include <algorithm>
#include <optional>

#include "furrow/view/view.hpp"

namespace furrow::view {

namespace {

const std::string& type_of(const ValidatedNode& n) { return n.type->info->contract.type_name; }

// "node.port" feeding input `port` of node `id`.
std::optional<std::pair<std::string, std::string>> feed_of(const GraphSpec& spec, const std::string& id,
                                                           const std::string& port) {
  for (const auto& e : spec.edges) {
    if (e.to_node == id && e.to_port == port && !e.feedback) return std::make_pair(e.from_node, e.from_port);
  }
  return std::nullopt;
}

std::optional<std::pair<std::string, std::string>> output_of(const ValidatedGraph& g, const std::string& type,
                                                             const std::string& port) {
  for (const auto& n : g.nodes) {
    if (type_of(n) == type && n.type->info->contract.output_index(std::string_view(port)) >= 0) {
      return std::make_pair(n.id, port);
    }
  }
  return std::nullopt;
}

}  // namespace

GraphSpec add_taps(const ValidatedGraph& g, std::vector<std::string>* chosen) {
  GraphSpec spec = g.spec;
  std::map<std::string, std::pair<std::string, std::string>> taps;

  // The estimate: what the graph writes to trajectory.tum (every ready graph does), else the
  // filter's or the odometry's pose.
  for (const auto& n : g.nodes) {
    if (type_of(n) != "io.tum_sink") continue;
    const auto it = n.values.find("path");
    if (it == n.values.end()) continue;
    const std::string& path = std::get<std::string>(it->second);
    if (path.size() >= 14 && path.compare(path.size() - 14, 14, "trajectory.tum") == 0 &&
        (path.size() == 14 || path[path.size() - 15] == '/')) {
      if (auto f = feed_of(spec, n.id, "pose")) taps["pose"] = *f;
      break;
    }
  }
  if (!taps.count("pose")) {
    if (auto f = output_of(g, "fusion.ekf", "pose")) taps["pose"] = *f;
    else if (auto f2 = output_of(g, "vo.odometry", "pose")) taps["pose"] = *f2;
  }
  if (auto f = output_of(g, "capture.dataset", "groundtruth")) taps["truth"] = *f;
  if (auto f = output_of(g, "stereo.range_bearing", "range")) taps["fix"] = *f;
  if (auto f = output_of(g, "fusion.ekf", "nis")) taps["nis"] = *f;
  if (auto f = output_of(g, "fusion.ekf", "diagnostics")) taps["diagnostics"] = *f;
  // The image and the tracks found in it (same pixels): the first KLT node and what feeds it.
  for (const auto& n : g.nodes) {
    if (type_of(n) == "vo.klt" || type_of(n) == "vo.phase_correlation") {
      if (auto f = feed_of(spec, n.id, "image")) taps["image"] = *f;
      taps["flow"] = {n.id, "flow"};
      break;
    }
  }
  if (!taps.count("image")) {
    if (auto f = output_of(g, "capture.dataset", "down")) taps["image"] = *f;
  }

  if (taps.empty()) return spec;  // nothing to draw but the stats (hello.yaml)
  std::string id = "view";
  auto taken = [&](const std::string& s) {
    return std::any_of(spec.nodes.begin(), spec.nodes.end(), [&](const NodeSpec& n) { return n.id == s; });
  };
  for (int k = 2; taken(id); ++k) id = "view" + std::to_string(k);
  NodeSpec tap;
  tap.id = id;
  tap.type = "view.tap";
  tap.where.file = "--view";
  tap.type_where = tap.where;
  spec.nodes.push_back(tap);
  for (const auto& [port, from] : taps) {
    EdgeSpec e;
    e.from_node = from.first;
    e.from_port = from.second;
    e.to_node = id;
    e.to_port = port;
    // Live mode: the view never holds a source back; a packet it is too slow for is dropped.
    e.queue = QueuePolicy::kLatest;
    e.capacity = 64;
    e.where = tap.where;
    spec.edges.push_back(e);
    if (chosen) chosen->push_back(port + " <- " + from.first + "." + from.second);
  }
  return spec;
}

}  // namespace furrow::view
