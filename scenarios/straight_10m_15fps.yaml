# Thesis 4.3 / 4.4: straight 10 m run at 15 fps with the downward camera (640x480), errors every
# 0.5 m over 10 m. Closed loop on a straight path, stops after 10 m.
name: straight_10m_15fps
seed: 11
vehicle:
  start: {x: 1.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 10}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 15}
  groundtruth: {rate_hz: 15}
texture: procedural
