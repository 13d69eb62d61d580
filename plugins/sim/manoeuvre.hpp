// SPDX-License-Identifier: Apache-2.0
#pragma once

// Scripted manoeuvres for the power-tiller model: a timeline of piecewise-constant actuator
// commands, written in YAML or built in code (the thesis validation manoeuvre of 3.3.5.2).
//
// YAML form (every error names file:line:column, all errors of a file are reported at once):
//
//   name: thesis_3_3_5_2        # optional
//   segments:                   # required, non-empty, in time order
//     - duration: 20.0          # [s], required, > 0
//       gear: 3                 # int: 0 neutral, 1..N forward, -1..-M reverse
//       throttle: 0.8           # [0, 1]
//       main_clutch: 1          # [0, 1], 1 = engaged
//       left_clutch: 1          # [0, 1], 1 = engaged
//       right_clutch: 1         # [0, 1], 1 = engaged
//       brake: 0                # [0, 1]
//       note: straight          # optional free text
//     - duration: 5.0
//       right_clutch: 0         # omitted fields carry over from the previous segment
//
// The first segment starts from initial_command() (power_tiller_model.hpp).
// Thread safety: all functions are pure; Manoeuvre is a plain value.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sim/power_tiller_model.hpp"

namespace furrow::sim {

struct Manoeuvre {
  std::string name;
  std::vector<CommandSegment> segments;  // first starts at 0, strictly increasing starts
  std::vector<std::string> notes;        // one per segment, may be empty strings
  std::int64_t end_ns = 0;               // end of the last segment

  // Command in force at `t_ns` (the last segment's command stays in force after end_ns; before 0,
  // the first segment's).
  const ActuatorCommand& command_at(std::int64_t t_ns) const;
  // Appends a segment of `duration_s` seconds. Throws std::invalid_argument if duration_s <= 0.
  Manoeuvre& then(double duration_s, const ActuatorCommand& command, std::string note = {});
};

// One problem in a manoeuvre file; line and column are 1-based (yaml-cpp marks are 0-based),
// 0 when the problem has no position (e.g. unreadable file).
struct ManoeuvreDiagnostic {
  std::string file;
  int line = 0;
  int column = 0;
  std::string message;

  std::string to_string() const;  // "file:line:column: message"
};

struct ManoeuvreLoadResult {
  std::optional<Manoeuvre> manoeuvre;  // set iff errors is empty
  std::vector<ManoeuvreDiagnostic> errors;

  bool ok() const { return errors.empty(); }
  std::string error_text() const;  // every diagnostic, one per line
};

// Parses YAML text; `source_name` is used as the file name in diagnostics. Gears are checked
// against `params`.
ManoeuvreLoadResult parse_manoeuvre(const std::string& yaml_text, const std::string& source_name,
                                    const PowerTillerParams& params = {});
ManoeuvreLoadResult load_manoeuvre_file(const std::string& path,
                                        const PowerTillerParams& params = {});

// Thesis 3.3.5.2: (1) straight for 20 s in third gear with both steering clutches engaged,
// (2) right clutch disengaged for 5 s with the left one engaged, (3) right clutch engaged again,
// straight for 25 s. The thesis does not give the throttle or say how the tractor started; we start
// parked with the engine at rated speed, engage the main clutch at t = 0 and hold the throttle.
struct ValidationManoeuvreOptions {
  int gear = 3;
  double throttle = 0.8;
  double straight_before_s = 20.0;
  double turn_s = 5.0;
  double straight_after_s = 25.0;
  double turn_brake = 0.0;  // the thesis manoeuvre uses the clutch alone
};
Manoeuvre thesis_validation_manoeuvre(const ValidationManoeuvreOptions& options = {});

// Sample times 0, period, 2 period, ... up to and including end_ns.
std::vector<std::int64_t> regular_stamps(std::int64_t end_ns, std::int64_t period_ns);

}  // namespace furrow::sim
