# Thesis 4.4 / Table 4.1: 10 m x 10 m square loop on textured ground (tilled soil), downward camera
# 640x480 at 30 Hz; the loop-closure error is the final-position error. Closed loop on the planned
# square (pure-pursuit-like clutch/brake controller, pivot turns at the corners).
name: square_loop_textured
seed: 21
vehicle:
  start: {x: 2.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: square_loop, side_m: 10, turn: left}
  controller: {gear: 3, throttle: 0.8, lookahead_m: 1.0}
sensors:
  down: {preset: tractor, rate_hz: 30}
  # The forward-tilted second camera (thesis 4.4) for the two-camera variant of loop_closing.
  front: {preset: forward, rate_hz: 30}
  groundtruth: {rate_hz: 30}
texture: procedural
