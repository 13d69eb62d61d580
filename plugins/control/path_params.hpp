// SPDX-License-Identifier: Apache-2.0
#pragma once
// The path parameters shared by control.path_follower and control.cross_track (same names, same
// defaults), so a graph gives both nodes the same pattern from the same ${vars}.
#include <string>
#include <vector>

#include "control/path.hpp"
#include "furrow/node.hpp"
#include "furrow/status.hpp"

namespace furrow::control {

struct PathParams {  // defaults: TillingSpec's
  std::string path_file;
  std::vector<double> start_pose{TillingSpec{}.start_x, TillingSpec{}.start_y,
                                 TillingSpec{}.start_theta};
  double pass_length = TillingSpec{}.pass_length;
  double pass_spacing = TillingSpec{}.pass_spacing;
  int passes = TillingSpec{}.passes;
  std::string turn = TillingSpec{}.first_turn > 0 ? "left" : "right";
  double turn_radius = TillingSpec{}.turn_radius;
};

// Declares the PathParams members of P (P derives from PathParams).
template <class P>
void declare_path_params(Contract<P>& c) {
  c.template param<std::string>(&P::path_file, "path_file",
                                "path YAML (start + line/arc segments, docs/control.md); empty = "
                                "the tilling pattern below");
  c.template param<std::vector<double>>(&P::start_pose, "start_pose",
                                        "start of the first pass [x m, y m, heading rad], world")
      .size(3)
      .unit("m, m, rad");
  c.template param<double>(&P::pass_length, "pass_length", "length of each pass")
      .range(0.1, 1000)
      .unit("m");
  c.template param<double>(&P::pass_spacing, "pass_spacing",
                           "distance between neighbouring passes (working width); >= 2 turn_radius")
      .range(0.0, 100)
      .unit("m");
  c.template param<int>(&P::passes, "passes", "number of passes").range(1, 1000);
  c.template param<std::string>(&P::turn, "turn", "side of the first headland turn (then alternate)")
      .choices({"left", "right"});
  c.template param<double>(&P::turn_radius, "turn_radius",
                           "headland arc radius; Tf/2 = 0.3 m is a pivot about the braked wheel")
      .range(0.05, 50)
      .unit("m");
}

// The planned path: from path_file (resolved by the caller) or the tilling parameters.
Status make_path(const PathParams& p, const std::string& resolved_path_file, Path& out);

}  // namespace furrow::control
