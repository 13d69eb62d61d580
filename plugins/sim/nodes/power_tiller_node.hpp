// SPDX-License-Identifier: Apache-2.0
#pragma once
// sim.power_tiller: the power-tiller model of thesis 3.3 (eq. 3.1-3.20, Table 3.1) as a source.
//
// Integrates sim::PowerTillerModel with fixed-step RK4 (1 ms by default) and emits, every
// 1 / rate_hz seconds of stamp time, the ground-truth pose (world_T_body, axle centre), the full
// state and the actuator command in force. Commands come from a manoeuvre file (`manoeuvre`,
// format in docs/simulator.md) or, when the optional `command` input is wired as a feedback edge
// from a controller, from the graph (the newest command received holds until the next). The
// optional `end` input (feedback edge, e.g. control.path_follower's `done`) ends the run
// `end_delay_s` after a packet with a value > 0, so a closed loop stops when its controller is
// done (`duration_s` then only bounds a run that never gets there). Live mode paces itself at the
// stamps scaled by --realtime.
//
//   - id: tiller
//     type: sim.power_tiller
//     params: {manoeuvre: scenarios/manoeuvres/validation.yaml, rate_hz: 30}
#include <chrono>
#include <optional>
#include <string>

#include "furrow/msg/estimate.hpp"
#include "furrow/node.hpp"
#include "sim/manoeuvre.hpp"
#include "sim/power_tiller_model.hpp"

namespace furrow::sim {

class PowerTillerNode : public Node {
 public:
  struct Params {
    std::string manoeuvre;
    double rate_hz = 30.0;
    double duration_s = 0.0;
    double x = 0.0, y = 0.0, theta = 0.0;
    double integration_step_s = 1e-3;
    double end_delay_s = 1.0;
  };
  static constexpr Input<msg::ActuatorCommand> kCommand{
      "command", "actuator command from a controller (feedback edge); overrides the manoeuvre",
      true};
  static constexpr Input<msg::Scalar> kEnd{
      "end", "value > 0 ends the run end_delay_s later (feedback edge, e.g. a controller's done)",
      true};
  static constexpr Output<msg::Pose2D> kGroundtruth{"groundtruth",
                                                    "world_T_body at the axle centre"};
  static constexpr Output<msg::VehicleState> kState{
      "state", "full state (axle-centre position, body twist, wheel and engine speeds)"};
  static constexpr Output<msg::ActuatorCommand> kActuators{"actuators",
                                                           "command applied from this stamp on"};

  static void declare(Contract<Params>& c);
  explicit PowerTillerNode(const Params& p) : p_(p) {}
  Status open(Context& ctx) override;
  Status process(const InputSet& in, OutputSet& out) override;
  Status produce(OutputSet& out) override;

 private:
  ActuatorCommand command_at(std::int64_t t_ns) const;
  void advance_to(std::int64_t t_ns);

  Params p_;
  Context* ctx_ = nullptr;
  std::optional<PowerTillerModel> model_;
  std::optional<Manoeuvre> manoeuvre_;
  std::optional<ActuatorCommand> graph_command_;
  std::int64_t end_ns_ = 0;
  std::optional<std::int64_t> end_requested_ns_;
  std::int64_t k_ = 0;
  std::int64_t t_ns_ = 0;
  std::chrono::steady_clock::time_point wall0_;
};

}  // namespace furrow::sim
