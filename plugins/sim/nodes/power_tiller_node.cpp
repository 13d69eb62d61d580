// SPDX-License-Identifier: Apache-2.0
#include "sim/nodes/power_tiller_node.hpp"

#include <cmath>
#include <filesystem>
#include <thread>

#include "furrow/plugin.hpp"
#include "sim/nodes/scene.hpp"

namespace furrow::sim {

void PowerTillerNode::declare(Contract<Params>& c) {
  c.summary("Power-tiller model (RK4) as a source of ground truth, state and applied commands")
      .source()
      .thesis("3.3, eq. 3.1-3.20, Table 3.1")
      .description(
          "Commands come from `manoeuvre` or, when `command` is wired (feedback edge from a "
          "controller), from the graph. Ground truth is the axle centre (body frame origin).")
      .example(
          "- id: tiller\n  type: sim.power_tiller\n  params: {manoeuvre: my_manoeuvre.yaml, "
          "rate_hz: 30}");
  c.input(kCommand).input(kEnd);
  c.output(kGroundtruth).output(kState).output(kActuators);
  c.param(&Params::manoeuvre, "manoeuvre",
          "manoeuvre YAML file (docs/simulator.md); empty = parked until a command arrives");
  c.param(&Params::rate_hz, "rate_hz", "output rate in stamp time").range(0.1, 1000).unit("Hz");
  c.param(&Params::duration_s, "duration_s", "stop after this time; 0 = end of the manoeuvre")
      .range(0, 1e5)
      .unit("s");
  c.param(&Params::x, "x", "initial axle-centre x in the world").unit("m");
  c.param(&Params::y, "y", "initial axle-centre y in the world").unit("m");
  c.param(&Params::theta, "theta", "initial heading, CCW from world x").unit("rad");
  c.param(&Params::integration_step_s, "integration_step_s", "fixed RK4 step")
      .range(1e-5, 0.01)
      .unit("s");
  c.param(&Params::end_delay_s, "end_delay_s",
          "with `end` wired: the run ends this long after the end packet's stamp")
      .range(0, 1e5)
      .unit("s");
}

Status PowerTillerNode::open(Context& ctx) {
  ctx_ = &ctx;
  PowerTillerParams params;
  params.integration_step = p_.integration_step_s;
  try {
    model_.emplace(params);
  } catch (const std::exception& e) {
    return Status::error(std::string("invalid model parameters: ") + e.what());
  }
  manoeuvre_.reset();
  if (!p_.manoeuvre.empty()) {
    std::filesystem::path path(p_.manoeuvre);
    std::error_code ec;
    if (path.is_relative() && !std::filesystem::exists(path, ec) &&
        std::filesystem::exists(ctx.graph_dir() / path, ec)) {
      path = ctx.graph_dir() / path;
    }
    ManoeuvreLoadResult r = load_manoeuvre_file(path.string(), params);
    if (!r.ok()) return Status::error("manoeuvre: " + r.error_text());
    manoeuvre_ = std::move(*r.manoeuvre);
  }
  end_ns_ = p_.duration_s > 0 ? from_seconds(p_.duration_s) : manoeuvre_ ? manoeuvre_->end_ns : 0;
  if (end_ns_ <= 0) {
    return Status::error("duration_s must be > 0 when no manoeuvre file gives the duration");
  }
  model_->reset(state_at_axle_pose(params, {p_.x, p_.y, p_.theta}));
  k_ = 0;
  t_ns_ = 0;
  graph_command_.reset();
  end_requested_ns_.reset();
  wall0_ = std::chrono::steady_clock::now();
  return Status::ok();
}

Status PowerTillerNode::process(const InputSet& in, OutputSet&) {
  if (const auto* c = in.get(kCommand)) {
    const ActuatorCommand& cmd = *c;
    const auto problems = validate_command(model_->params(), cmd);
    if (!problems.empty()) {
      return Status::error("bad command at " + std::to_string(in.stamp()) +
                           " ns: " + problems.front());
    }
    graph_command_ = cmd;
  }
  if (const auto* e = in.get(kEnd)) {
    if (e->value > 0 && !end_requested_ns_) end_requested_ns_ = in.stamp();
  }
  return Status::ok();
}

ActuatorCommand PowerTillerNode::command_at(std::int64_t t_ns) const {
  if (graph_command_) return *graph_command_;
  if (manoeuvre_) return manoeuvre_->command_at(t_ns);
  return initial_command();
}

void PowerTillerNode::advance_to(std::int64_t t_ns) {
  // Break the interval at every manoeuvre switch so each piece has one command.
  while (t_ns_ < t_ns) {
    std::int64_t piece_end = t_ns;
    if (!graph_command_ && manoeuvre_) {
      for (const auto& s : manoeuvre_->segments) {
        if (s.start_ns > t_ns_ && s.start_ns < piece_end) piece_end = s.start_ns;
      }
    }
    model_->step(command_at(t_ns_), to_seconds(piece_end - t_ns_));
    t_ns_ = piece_end;
  }
}

Status PowerTillerNode::produce(OutputSet& out) {
  if (ctx_->stop_requested()) return Status::end_of_stream();
  const std::int64_t t = from_seconds(static_cast<double>(k_) / p_.rate_hz);
  if (t > end_ns_) return Status::end_of_stream();
  if (end_requested_ns_ && t > *end_requested_ns_ + from_seconds(p_.end_delay_s))
    return Status::end_of_stream();
  try {
    advance_to(t);
  } catch (const std::exception& e) {
    return Status::error("model step to " + std::to_string(t) + " ns failed: " + e.what());
  }
  const State& s = model_->state();
  if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.theta)) {
    return Status::error("model state is not finite at " + std::to_string(t) + " ns");
  }
  if (ctx_->mode() == RunMode::kLive && ctx_->realtime_factor() > 0) {
    std::this_thread::sleep_until(
        wall0_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                     std::chrono::duration<double>(to_seconds(t) / ctx_->realtime_factor())));
  }
  const PowerTillerParams& params = model_->params();
  const PlanarPose pose = axle_pose(params, s);
  msg::Pose2D gt;
  gt.x = pose.x;
  gt.y = pose.y;
  gt.theta = pose.theta;
  msg::VehicleState vs;
  vs.x = pose.x;
  vs.y = pose.y;
  vs.theta = pose.theta;
  axle_twist(params, s, vs.v_forward, vs.v_lateral, vs.yaw_rate);
  vs.wheel_speed_left = s.omega_left;
  vs.wheel_speed_right = s.omega_right;
  vs.engine_speed = s.omega_engine;
  out.emit(kGroundtruth, t, gt);
  out.emit(kState, t, vs);
  out.emit(kActuators, t, command_at(t));
  ++k_;
  return Status::ok();
}

}  // namespace furrow::sim

FURROW_REGISTER_NODE(furrow::sim::PowerTillerNode, "sim.power_tiller")
