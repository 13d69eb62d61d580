# Thesis 7.1 field test: tilling pattern in a 10 m x 10 m field whose corner is the world origin,
# stereo station there (40 cm baseline, 640x480, 5 Hz), downward camera 640x480 at 30 Hz about
# 75 cm ahead of the axle. Passes along x, 1.5 m apart, headland turns at both ends, followed by
# the clutch/brake path controller on ground truth.
name: field_test
seed: 71
vehicle:
  manoeuvre: {pattern: tilling, field_m: [10, 10], margin_m: 1.0, pass_spacing_m: 1.5}
  controller: {gear: 3, throttle: 0.8, lookahead_m: 1.0}
sensors:
  down: {preset: tractor, rate_hz: 30}
  station: {rate_hz: 5, width: 640, height: 480, baseline_m: 0.40, lag_s: 0.2}
  groundtruth: {rate_hz: 30}
  actuators: {rate_hz: 30}
texture: procedural
