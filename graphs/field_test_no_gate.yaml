# graphs/field_test.yaml without the measurement validation gate: the thesis's Figure 7.6 run
# ("without the measurement validation gate EKF failed to localize the tractor"). Identical to
# field_test.yaml except `ekf.gate: none` (the same as `furrow run graphs/field_test.yaml
# --set ekf.gate=none`); keep the two in sync.
#
#   furrow run graphs/field_test_no_gate.yaml --var dataset=/tmp/ft --var out=/tmp/ftout_nogate
#   furrow eval --est /tmp/ftout_nogate/trajectory.tum --gt /tmp/ft/groundtruth.tum
name: field_test_no_gate
description: field_test without the validation gate (thesis Figure 7.6)
vars:
  dataset: out/datasets/field_test
  out: out/field_test_no_gate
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
  - id: detect
    type: stereo.tag_detect
    # The thresholds tuned on the station renders, as in graphs/station.yaml (pinned, not left
    # to the plugin's defaults).
    params: {hue_min: 345, hue_max: 10, sat_min: 0.8, val_min: 0.12, template_size: 20}
    inputs:
      stereo: data.stereo
  - id: match
    type: stereo.match
    params: {max_disparity: 160, row_tolerance: 1, refine_centroid: true}
    inputs:
      stereo: data.stereo
      tag: detect.tag
  - id: range_bearing
    type: stereo.range_bearing
    params:
      calibration: ${dataset}/calib/stereo.yaml
    inputs:
      tag: match.tag
      servo: data.servo

  # --- Fusion (thesis chapter 6) ---
  - id: ekf
    type: fusion.ekf
    doc: every fix is used, outliers included (the thesis's run without gating)
    params:
      init: params
      initial_sigma: [0.05, 0.05, 0.02]
      gate: none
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
