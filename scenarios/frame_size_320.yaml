# Thesis 4.3.1: frame size study, 320x240 downward camera (same field of view), straight 10 m at 30 fps.
name: frame_size_320
seed: 12
vehicle:
  start: {x: 1.0, y: 2.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 10}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  groundtruth: {rate_hz: 30}
texture: procedural
