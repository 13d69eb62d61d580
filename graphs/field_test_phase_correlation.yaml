# graphs/field_test.yaml with phase-correlation visual odometry instead of KLT + ICR: one FFT
# shift per downward frame (thesis 4.1), heading from the lateral shift of the camera ahead of
# the axle (4.1.1, vo.arc_motion); the method nodes are graphs/vo_phase_correlation.yaml's.
# Everything else is field_test.yaml's; keep the two in sync.
#
#   furrow run graphs/field_test_phase_correlation.yaml --var dataset=/tmp/ft --var out=/tmp/ftpc
#   furrow eval --est /tmp/ftpc/trajectory.tum --gt /tmp/ft/groundtruth.tum
name: field_test_phase_correlation
description: phase-correlation visual odometry fused with stereo range-bearing fixes in the gated EKF
vars:
  dataset: out/datasets/field_test
  out: out/field_test_phase_correlation
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, groundtruth]}

  # --- Relative localization: graphs/chains/vo_phase_correlation_arc.yaml (thesis 4.1, 4.1.1, 4.3.2) ---
  - id: down
    include: chains/vo_phase_correlation_arc.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, start: data.groundtruth}

  # --- Absolute localization: stereo station at the field corner (thesis chapter 5) ---
  - id: station
    include: chains/station.yaml
    vars: {calibration: "${dataset}/calib/stereo.yaml"}
    inputs: {stereo: data.stereo, servo: data.servo}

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
