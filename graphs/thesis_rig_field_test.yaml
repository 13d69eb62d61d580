# Furrow's default field-test graph (graphs/field_test.yaml, unchanged node for node) for a real
# station whose two cameras are not rectified: the pair goes through stereo.rectify with the
# rig's chessboard calibration first (as graphs/station_live.yaml does on the real station), and
# range_bearing reads the rectified geometry that stereo.rectify writes. For datasets with raw
# station images, e.g. those of scenarios/thesis_field_test.yaml (experiments/thesis_replication.yaml).
#
#   furrow run graphs/thesis_rig_field_test.yaml --var dataset=D --var out=O
#
# Writes what field_test.yaml writes, plus ${out}/rectified.yaml.
name: thesis_rig_field_test
description: KLT + ICR visual odometry fused with stereo range-bearing fixes in the gated EKF
vars:
  dataset: out/datasets/field_test
  out: out/field_test
  down_height: "0.60"
  down_ahead: "0.75"
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, groundtruth]}

  # --- Relative localization: graphs/vo_klt_icr.yaml's chain (thesis 4.2, 4.2.1, 4.2.2, 4.3.2) ---
  - id: undistort
    type: undistort
    params: {calibration: "${dataset}/calib/down.yaml", width: 320, height: 240}
    inputs: {in: data.down}
  # --- method ---
  - id: flow
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: undistort.out}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}"}
    inputs: {flow: flow.flow}
  - id: motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: project.flow}
  # --- end of method ---
  - id: odometry
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: data.groundtruth}

  # --- Absolute localization: stereo station at the field corner (thesis chapter 5) ---
  - id: rectify
    type: stereo.rectify
    params: {calibration: "${dataset}/calib/stereo.yaml", write_calibration: "${out}/rectified.yaml"}
    inputs:
      in: data.stereo
  - id: detect
    type: stereo.tag_detect
    # The thresholds tuned on the station renders, as in graphs/station.yaml (pinned, not left
    # to the plugin's defaults).
    params: {hue_min: 345, hue_max: 10, sat_min: 0.8, val_min: 0.12, template_size: 20}
    inputs:
      stereo: rectify.out
  - id: match
    type: stereo.match
    params: {max_disparity: 160, row_tolerance: 1, refine_centroid: true}
    inputs:
      stereo: rectify.out
      tag: detect.tag
  - id: range_bearing
    type: stereo.range_bearing
    params:
      calibration: ${out}/rectified.yaml
    inputs:
      tag: match.tag
      servo: data.servo

  # --- Fusion (thesis chapter 6) ---
  - id: ekf
    type: fusion.ekf
    doc: the gate is inside the filter so it judges each fix against the prediction at its stamp
    params:
      init: params
      initial_sigma: [0.05, 0.05, 0.02]
      gate: chi_square
      gate_probability: 0.95
    inputs:
      increment: odometry.increment
      fix: range_bearing.range
      start: data.groundtruth

  # --- Outputs ---
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs:
      pose: ekf.pose
  - id: vo_trajectory
    type: io.tum_sink
    params: {path: "${out}/vo_trajectory.tum"}
    inputs:
      pose: odometry.pose
  - id: stereo_position
    type: fusion.fix_position
    inputs:
      fix: range_bearing.range
  - id: stereo_trajectory
    type: io.tum_sink
    params: {path: "${out}/stereo_trajectory.tum"}
    inputs:
      pose: stereo_position.pose
  - id: stereo_fixes
    type: util.csv_sink
    params: {path: "${out}/stereo_fixes.csv"}
    inputs:
      in: stereo_position.pose
  - id: nis
    type: util.csv_sink
    params: {path: "${out}/nis.csv"}
    inputs:
      in: ekf.nis
