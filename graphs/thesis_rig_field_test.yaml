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
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, groundtruth]}

  # --- Relative localization: graphs/chains/vo_klt_icr.yaml (thesis 4.2, 4.2.1, 4.2.2, 4.3.2) ---
  - id: down
    include: chains/vo_klt_icr.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, start: data.groundtruth}

  # --- Absolute localization: stereo station at the field corner (thesis chapter 5) ---
  - id: rectify
    type: stereo.rectify
    params: {calibration: "${dataset}/calib/stereo.yaml", write_calibration: "${out}/rectified.yaml"}
    inputs:
      in: data.stereo
  - id: station
    include: chains/station.yaml
    vars: {calibration: "${out}/rectified.yaml"}
    inputs: {stereo: rectify.out, servo: data.servo}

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
      increment: down.increment
      fix: station.fix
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
      pose: down.pose
  - id: stereo_position
    type: fusion.fix_position
    inputs:
      fix: station.fix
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
