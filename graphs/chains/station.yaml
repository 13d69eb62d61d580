# The stereo station's measurement chain, written once (thesis chapter 5): red-ball detection in
# both images (5.3), matching along the rows (5.4), range and bearing from the disparity and the
# pan servo (5.5). Included by graphs/field_test*.yaml, graphs/station.yaml and the other graphs
# that localize with the station.
#
#   - id: station
#     include: chains/station.yaml
#     vars: {calibration: "${dataset}/calib/stereo.yaml"}
#     inputs: {stereo: data.stereo, servo: data.servo}
#
# The thresholds are the ones tuned on the station renders (pinned here, not left to the plugin's
# defaults); `params: {range_bearing.max_range: 15}` on the include, or --set
# station.range_bearing.max_range=15, tunes one node.
name: station
inputs:
  stereo: rectified stereo pairs (StereoFrame)
  servo: pan servo angle (ServoState)
outputs:
  fix: range_bearing.range
  tag: match.tag
vars:
  calibration: ""
  # Live mode: `latest` lets detection drop pairs it cannot keep up with (counted in --stats).
  detect_queue: fifo
nodes:
  - id: detect
    type: stereo.tag_detect
    params: {hue_min: 345, hue_max: 10, sat_min: 0.8, val_min: 0.12, template_size: 20}
    inputs:
      stereo: {from: inputs.stereo, queue: "${detect_queue}"}
  - id: match
    type: stereo.match
    params: {max_disparity: 160, row_tolerance: 1, refine_centroid: true}
    inputs:
      stereo: inputs.stereo
      tag: detect.tag
  - id: range_bearing
    type: stereo.range_bearing
    params:
      calibration: "${calibration}"
    inputs:
      tag: match.tag
      servo: inputs.servo
