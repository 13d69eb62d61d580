# Calibration for graphs/closed_loop_sim.yaml: the same sensors as that graph's sim.camera
# (tractor preset, 320x240) and sim.stereo_station (640x480, focal 700 px, 40 cm baseline), so
# `furrow sim` writes their calib/down.yaml and calib/stereo.yaml exactly as for a recorded
# dataset. The run itself is a token 0.2 s (a few frames, one stereo pair); only calib/ is used.
#   furrow sim scenarios/closed_loop_calib.yaml --out out/datasets/closed_loop_calib
# Keep the sensor settings here and in graphs/closed_loop_sim.yaml in step.
name: closed_loop_calib
seed: 1
duration_s: 0.2
vehicle:
  start: {x: 1.0, y: 1.0, theta: 0.0}
  manoeuvre: {pattern: straight, length_m: 5}
  controller: {gear: 3, throttle: 0.8}
sensors:
  down: {preset: tractor, rate_hz: 30, width: 320, height: 240}
  station: {rate_hz: 5, width: 640, height: 480, focal_px: 700, baseline_m: 0.40,
            mount_height_m: 1.0}
  groundtruth: {rate_hz: 30}
texture: procedural
