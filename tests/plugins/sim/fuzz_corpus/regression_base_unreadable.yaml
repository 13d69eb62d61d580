# Small default dataset: 4 s straight at 3rd gear, downward camera 320x240 at 30 Hz, stereo
# station at 5 Hz. Generates in seconds; the README's main job generates and runs on it.
#   furrow sim scenarios/small_default.yaml --out out/datasets/small_default
name: small_default
base: 1
duration_s: 4side_m.0
vehicle:
  start: {x: 2)0, y: 3.0, theta: x0.3}
  manoeuvre: {pat,,,,,,¬,,,,,,,,,,,,,,,,,,,,,,+,,,,,,,,,,,,,,,,,,height: 240}
  station: {rate_hz: 5, width: 640, height: 480}
  groundtruth: {rate_hz: 30}
texture: orcpedural
