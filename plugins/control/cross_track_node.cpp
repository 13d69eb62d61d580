// SPDX-License-Identifier: Apache-2.0
#include "control/cross_track_node.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>

#include "furrow/plugin.hpp"

namespace furrow::control {

void CrossTrackStats::add(int pass, double error) {
  const double e2 = error * error;
  if (pass >= 0 && pass < static_cast<int>(sum2.size())) {
    sum2[pass] += e2;
    ++count[pass];
  }
  total_sum2 += e2;
  ++samples;
  max_abs = std::max(max_abs, std::abs(error));
}

double CrossTrackStats::rms() const {
  return samples > 0 ? std::sqrt(total_sum2 / static_cast<double>(samples)) : 0.0;
}

double CrossTrackStats::rms(int pass) const {
  return count[pass] > 0 ? std::sqrt(sum2[pass] / static_cast<double>(count[pass])) : 0.0;
}

void CrossTrackNode::declare(Contract<Params>& c) {
  c.summary("Cross-track error of a pose stream against the planned passes: log, RMS and max")
      .thesis("7.1")
      .input_policy(InputPolicy::kSync)
      .example(
          "- id: cross_track_true\n  type: control.cross_track\n  params: {passes: 3, "
          "summary_path: out/cross_track_true.yaml}\n  inputs: {pose: tiller.groundtruth, "
          "segment: controller.segment}");
  c.input(kPose).input(kSegment);
  c.output(kCrossTrack);
  declare_path_params(c);
  c.param(&Params::summary_path, "summary_path",
          "YAML summary written at close (folders are created); empty = stderr line only");
}

Status CrossTrackNode::open(Context& ctx) {
  const std::string file = p_.path_file.empty() ? "" : ctx.resolve_path(p_.path_file).string();
  Status st = make_path(p_, file, path_);
  if (!st) return st;
  stats_ = CrossTrackStats(path_.passes());
  completed_ = false;
  summary_file_.clear();
  if (!p_.summary_path.empty()) {
    const std::filesystem::path out = p_.summary_path;
    std::error_code ec;
    if (out.has_parent_path()) std::filesystem::create_directories(out.parent_path(), ec);
    std::ofstream probe(out);
    if (!probe) return Status::error("summary_path: cannot write '" + p_.summary_path + "'");
    summary_file_ = out.string();
  }
  return Status::ok();
}

Status CrossTrackNode::process(const InputSet& in, OutputSet& out) {
  const msg::Pose2D* pose = in.get(kPose);
  const msg::Scalar* seg = in.get(kSegment);
  if (!pose || !seg) return Status::ok();
  const int n = static_cast<int>(path_.segments.size());
  const double v = seg->value;
  if (!std::isfinite(v) || v < 0) return Status::error("segment input is not a segment index");
  const int i = static_cast<int>(std::lround(v));
  if (i == n) {  // control.path_follower reports n once the pattern is done
    completed_ = true;
    return Status::ok();
  }
  if (i > n) {
    return Status::error("segment " + std::to_string(i) + " is beyond this node's path (" +
                         std::to_string(n) +
                         " segments): give it the same path parameters as control.path_follower");
  }
  const Segment& s = path_.segments[i];
  if (!s.pass) return Status::ok();
  if (!std::isfinite(pose->x) || !std::isfinite(pose->y)) return Status::ok();
  const double e = cross_track(s, pose->x, pose->y);
  stats_.add(s.pass_index, e);
  out.emit(kCrossTrack, in.stamp(), msg::Scalar{e});
  return Status::ok();
}

Status CrossTrackNode::close(Context& ctx) {
  std::ostringstream line;
  line << std::fixed << std::setprecision(4) << "cross-track on passes: RMS " << stats_.rms()
       << " m, max " << stats_.max_abs << " m over " << stats_.samples << " poses, "
       << (completed_ ? "pattern completed" : "pattern NOT completed");
  ctx.info(line.str());
  if (summary_file_.empty()) return Status::ok();
  std::ofstream f(summary_file_);
  f << std::setprecision(6);
  f << "passes_rms_m: " << stats_.rms() << "\n";
  f << "passes_max_m: " << stats_.max_abs << "\n";
  f << "pass_samples: " << stats_.samples << "\n";
  f << "completed: " << (completed_ ? "true" : "false") << "\n";
  f << "per_pass_rms_m: [";
  for (std::size_t k = 0; k < stats_.count.size(); ++k)
    f << (k ? ", " : "") << stats_.rms(static_cast<int>(k));
  f << "]\n";
  f.flush();
  if (!f) return Status::error("writing '" + summary_file_ + "' failed");
  return Status::ok();
}

}  // namespace furrow::control

FURROW_REGISTER_NODE(furrow::control::CrossTrackNode, "control.cross_track")
