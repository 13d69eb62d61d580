# Thesis 7.1 / Table 7.1 field test under the thesis's conditions: the clean field_test.yaml's
# tilling pattern and sensors, with every source of the error budget on at the thesis's hardware
# (docs/simulator.md, "Error budget"): two unsynchronised 640x480 USB web cameras with rolling
# shutter, auto exposure and white balance on a hand-built 40 cm platform that was never
# rectified, panned by a hobby servo at 5 Hz from a tripod levelled by eye, its clock synchronized
# with the tractor's before the run; the operator walking behind the tractor; a 640x480 downward
# web camera at 30 fps (KLT ran in real time at 320x240, 4.3.4) on a tractor rocking over tilled,
# soft soil, its engine shaking the bracket, dust on the lens, frames dropped and stamped late.
#   furrow sim scenarios/thesis_field_test.yaml --out out/datasets/thesis_field_test
# The station's two calibrations are in the dataset: calib/stereo.yaml (a chessboard calibration
# of the rig as built, for graphs that rectify) and calib/range_curve.yaml (the thesis's own
# disparity-range trend line, 5.5; its points in calib/range_points.yaml).
name: thesis_field_test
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
realism: {preset: thesis}
