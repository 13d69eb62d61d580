# Thesis 4.4.6 loop-closing test 1 (Table 4.1: 32.6 m, 8.13 %) under the thesis's conditions: the
# rover's downward camera (4.4.1: 50 cm high at the back, 23 x 17 cm field of view, 320x240 at
# 30 fps) and the forward-tilted second camera (320x240), a slow closed loop (first gear, about
# 0.4 m/s; the rover drove at up to 0.3 m/s) of 8 m x 8 m = 32 m on textured (tilled) ground, every
# ground-camera source of the error budget on (docs/simulator.md, "Error budget").
#   furrow sim scenarios/thesis_loop_textured.yaml --out out/datasets/thesis_loop_textured
name: thesis_loop_textured
seed: 41
vehicle:
  start: {x: 2.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: square_loop, side_m: 8, turn: left}
  controller: {gear: 1, throttle: 0.8, lookahead_m: 0.8}
sensors:
  down: {preset: rover, rate_hz: 30, width: 320, height: 240}
  front: {preset: forward, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
  actuators: {rate_hz: 30}
texture: procedural
realism: {preset: thesis}
