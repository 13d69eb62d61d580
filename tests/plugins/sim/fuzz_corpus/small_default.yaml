# Small default dataset: 4 s straight at 3rd gear, downward camera 320x240 at 30 Hz, stereo
# station at 5 Hz. Generates in seconds; the README's main job generates and runs on it.
#   furrow sim scenarios/small_default.yaml --out out/datasets/small_default
name: small_default
seed: 1
duration_s: 4.0
vehicle:
  start: {x: 2.0, y: 3.0, theta: 0.3}
  manoeuvre: {pattern: straight, length_m: 20}   # longer than 4 s of driving: the clock ends it
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  station: {rate_hz: 5, width: 640, height: 480}
  groundtruth: {rate_hz: 30}
texture: procedural
