// SPDX-License-Identifier: Apache-2.0
#include "vo/arc_motion_node.hpp"

#include <algorithm>
#include <cmath>

#include "furrow/plugin.hpp"

namespace furrow::vo {
namespace {

double median_of(std::vector<double> v) {
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + mid, v.end());
  const double hi = v[mid];
  if (v.size() % 2 == 1) return hi;
  return 0.5 * (hi + *std::max_element(v.begin(), v.begin() + mid));
}

}  // namespace

void ArcMotionNode::declare(Contract<Params>& c) {
  c.summary("Heading from the lateral shift of a camera ahead of the axle (no-slip arc model)");
  c.description(
      "A camera L m ahead of the axle moves sideways by about L * dtheta when the vehicle turns; "
      "the arc model dx = ds sinc(dtheta) + L (cos dtheta - 1), dy = ds (1 - cos dtheta) / dtheta "
      "+ L sin dtheta is inverted by Newton iteration. Optional driving-intention filter.");
  c.thesis("4.1.1");
  c.example("- id: motion\n  type: vo.arc_motion\n  inputs: {flow: project.flow}");
  c.input_policy(InputPolicy::kLatest);
  c.input(kFlow);
  c.input(kActuators);
  c.output(kDisplacement);
  c.param(&Params::min_offset, "min_offset",
          "camera ground points closer than this ahead of the axle make heading unobservable "
          "(error)")
      .range(1e-3, 10)
      .unit("m");
  c.param(&Params::vector_std, "vector_std",
          "displacement std of a single-vector field at confidence 1 (divided by sqrt(confidence))")
      .range(1e-9, 1)
      .unit("m");
  c.param(&Params::intention_filter, "intention_filter",
          "drop rotations that contradict the commanded manoeuvre (needs input actuators)");
  c.param(&Params::straight_max_dtheta, "straight_max_dtheta",
          "largest rotation per frame accepted while driving straight")
      .range(0, 1)
      .unit("rad");
  c.param(&Params::turn_max_dtheta, "turn_max_dtheta",
          "largest rotation per frame accepted in the commanded direction")
      .range(0, 1)
      .unit("rad");
  c.param(&Params::wrong_way_dtheta, "wrong_way_dtheta",
          "largest rotation per frame accepted against the commanded direction")
      .range(0, 1)
      .unit("rad");
}

DrivingIntention ArcMotionNode::intention_of(const msg::ActuatorCommand& a) {
  if (a.brake > 0.5 || a.main_clutch < 0.5) return DrivingIntention::kStopped;
  const bool left = a.left_clutch >= 0.5, right = a.right_clutch >= 0.5;
  if (left && right) return DrivingIntention::kStraight;
  if (!left && right) return DrivingIntention::kTurnLeft;  // left wheel free: pivots left
  if (left && !right) return DrivingIntention::kTurnRight;
  return DrivingIntention::kStopped;
}

Status ArcMotionNode::open(Context& ctx) {
  ctx_ = &ctx;
  return Status::ok();
}

Status ArcMotionNode::process(const InputSet& in, OutputSet& out) {
  const msg::GroundFlow* f = in.get(kFlow);
  if (!f) return Status::ok();  // an actuator packet alone (merge policy): nothing to emit
  std::vector<double> px, py, qx, qy;
  for (const msg::Track& t : f->tracks) {
    if (!std::isfinite(t.prev.x) || !std::isfinite(t.prev.y) || !std::isfinite(t.cur.x) ||
        !std::isfinite(t.cur.y)) {
      continue;
    }
    px.push_back(t.prev.x);
    py.push_back(t.prev.y);
    qx.push_back(t.cur.x);
    qy.push_back(t.cur.y);
  }
  const bool first = first_field_;
  first_field_ = false;
  if (px.empty() || !(f->confidence > 0.0)) {
    report_no_motion(*ctx_, *f, px.size(), 1, first);
    out.emit(kDisplacement, in.stamp(), no_motion(f->camera));
    return Status::ok();
  }
  const double offset = median_of(qx);
  if (!(offset >= p_.min_offset)) {
    return Status::error("camera ground point is " + format_param_value(offset) +
                         " m ahead of the axle (min_offset " + format_param_value(p_.min_offset) +
                         " m): heading from lateral shift needs a camera ahead of the axle; set "
                         "`ahead` of vo.ground_projection");
  }
  // Displacement of the camera's ground point in body(k-1): where it is now minus where it was.
  std::vector<double> dxs(px.size()), dys(px.size());
  for (std::size_t i = 0; i < px.size(); ++i) {
    dxs[i] = px[i] - qx[i];
    dys[i] = py[i] - qy[i];
  }
  const double dx = median_of(dxs), dy = median_of(dys);
  ArcIncrement arc = heading_from_camera_displacement(dx, dy, offset);
  if (p_.intention_filter) {
    DrivingIntention intent = DrivingIntention::kUnknown;
    if (const msg::ActuatorCommand* a = in.get(kActuators)) intent = intention_of(*a);
    IntentionFilterParams fp;
    fp.straight_max_dtheta = p_.straight_max_dtheta;
    fp.turn_max_dtheta = p_.turn_max_dtheta;
    fp.wrong_way_dtheta = p_.wrong_way_dtheta;
    const FilteredHeading h = filter_heading(arc.dtheta, intent, fp);
    if (h.rejected) {
      ctx_->count("heading_rejected");
      arc.dtheta = 0.0;
      arc.ds = dx;  // straight: the camera moved as the axle did
    }
  }
  msg::GroundDisplacement g = no_motion(f->camera);
  const double th = arc.dtheta;
  const double sinc = std::abs(th) < 1e-9 ? 1.0 - th * th / 6.0 : std::sin(th) / th;
  const double versine = std::abs(th) < 1e-9 ? th / 2.0 : (1.0 - std::cos(th)) / th;
  g.dx = arc.ds * sinc;
  g.dy = arc.ds * versine;
  g.dtheta = th;
  double var = 0.0;
  if (px.size() >= 2) {
    double mx = 0, my = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
      mx += dxs[i];
      my += dys[i];
    }
    mx /= px.size();
    my /= px.size();
    double vx = 0, vy = 0;
    for (std::size_t i = 0; i < px.size(); ++i) {
      vx += (dxs[i] - mx) * (dxs[i] - mx);
      vy += (dys[i] - my) * (dys[i] - my);
    }
    const double n = static_cast<double>(px.size());
    g.var_dx = std::max(vx / (n - 1) / n, 1e-12);
    g.var_dy = std::max(vy / (n - 1) / n, 1e-12);
  } else {
    var = p_.vector_std * p_.vector_std / std::max(f->confidence, 1e-3);
    g.var_dx = var;
    g.var_dy = var;
  }
  g.var_dtheta = g.var_dy / (offset * offset);  // dtheta ~ dy / L
  g.confidence = std::clamp(f->confidence, 0.0, 1.0);
  if (!displacement_is_finite(g)) {
    ctx_->degraded("non_finite");
    g = no_motion(f->camera);
  }
  out.emit(kDisplacement, in.stamp(), g);
  return Status::ok();
}

}  // namespace furrow::vo

FURROW_REGISTER_NODE(furrow::vo::ArcMotionNode, "vo.arc_motion")
