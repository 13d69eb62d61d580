// SPDX-License-Identifier: Apache-2.0
#include "control/path_params.hpp"

namespace furrow::control {

Status make_path(const PathParams& p, const std::string& resolved_path_file, Path& out) {
  if (!p.path_file.empty()) {
    PathLoad r = load_path_file(resolved_path_file);
    if (!r.ok()) {
      std::string msg = "path_file: " + r.errors.front();
      for (std::size_t i = 1; i < r.errors.size(); ++i) msg += "; " + r.errors[i];
      return Status::error(msg);
    }
    out = std::move(*r.path);
    return Status::ok();
  }
  TillingSpec spec;
  spec.start_x = p.start_pose.at(0);
  spec.start_y = p.start_pose.at(1);
  spec.start_theta = p.start_pose.at(2);
  spec.pass_length = p.pass_length;
  spec.pass_spacing = p.pass_spacing;
  spec.passes = p.passes;
  spec.first_turn = p.turn == "right" ? -1 : 1;
  spec.turn_radius = p.turn_radius;
  const auto problems = validate(spec);
  if (!problems.empty()) {
    std::string msg = problems.front();
    for (std::size_t i = 1; i < problems.size(); ++i) msg += "; " + problems[i];
    return Status::error(msg);
  }
  out = plan_tilling(spec);
  return Status::ok();
}

}  // namespace furrow::control
