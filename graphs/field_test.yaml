# The thesis's full localization system (chapter 7, Table 7.1): downward-camera KLT visual
# odometry fused with stereo-station range-bearing fixes in the gated EKF of chapter 6.
#
#   furrow sim scenarios/field_test.yaml --out /tmp/ft
#   furrow run graphs/field_test.yaml --var dataset=/tmp/ft --var out=/tmp/ftout --stats
#   furrow eval --est /tmp/ftout/trajectory.tum --gt /tmp/ft/groundtruth.tum
#
# Writes ${out}/trajectory.tum (EKF), ${out}/vo_trajectory.tum (VO alone, thesis Figure 7.4),
# ${out}/stereo_trajectory.tum and ${out}/stereo_fixes.csv (station alone, Figure 7.5: tag
# position from each fix) and ${out}/nis.csv (NIS of every gated fix, eq. 6.10).
# A/B: `--set ekf.gate=none` is the thesis's run without gating (Figure 7.6); see also
# graphs/field_test_no_gate.yaml and graphs/field_test_phase_correlation.yaml.
# The chains are graphs/chains/vo_klt_icr.yaml (camera mounting and calibration from the
# dataset) and graphs/chains/station.yaml: `--set down.flow.max_features=300`,
# `--var down.camera.height=0.55` (docs/graph_yaml.md "Subgraphs").
# The start pose (VO and EKF) is the dataset's first groundtruth pose, as in graphs/vo_*.yaml (the
# thesis's world frame is the station, so the start must be known). Without one, use
# `--set ekf.init=first_fix` (position from the first fix, heading from initial_pose[2]).
name: field_test
description: KLT + ICR visual odometry fused with stereo range-bearing fixes in the gated EKF
vars:
  dataset: out/datasets/field_test
  out: out/field_test
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, groundtruth]}

  # --- Relative localization: the downward VO chain (thesis 4.2, 4.2.1, 4.2.2, 4.3.2) ---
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
