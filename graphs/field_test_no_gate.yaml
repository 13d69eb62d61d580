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
  - id: station
    include: chains/station.yaml
    vars: {calibration: "${dataset}/calib/stereo.yaml"}
    inputs: {stereo: data.stereo, servo: data.servo}

  # --- Fusion (thesis chapter 6) ---
  - id: ekf
    type: fusion.ekf
    doc: every fix is used, outliers included (the thesis's run without gating)
    params:
      init: params
      initial_sigma: [0.05, 0.05, 0.02]
      gate: none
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
