# The thesis's own localization method (chapters 4-7) as the thesis describes it, none of
# Furrow's improvements: for the replication of Table 7.1 on datasets made under the thesis's
# conditions (scenarios/thesis_field_test.yaml, experiments/thesis_replication.yaml).
#
#   furrow sim scenarios/thesis_field_test.yaml --out /tmp/tft
#   furrow run graphs/thesis_method_field_test.yaml --var dataset=/tmp/tft --var out=/tmp/tftout
#
# Differences from graphs/field_test.yaml, each the thesis's choice:
#   vo.klt     plain pyramidal LK from the previous position (4.2.1): no motion prior, no
#              constant-velocity prediction, no illumination-edge mask
#   vo.icr     heading = chord / distance to the median ICR (4.2.2), no scale compensation;
#              per-frame spread as the variance (4.4.4)
#   vo.odometry  eq. 4.6
#   stereo     template at Pmax, the first maximum of the smoothed colour mask (5.3), 20x20 always,
#              correlated on grey levels, whole-pixel disparity, no centroid refinement; the rig is
#              not rectified and range comes from the disparity-range trend line of the
#              calibration (5.5, the dataset's calib/range_curve.yaml, with the measurement
#              variance of that calibration, 6.0.6); bearing from the nominal 700 px focal length
#              and the commanded pan angle (a hobby servo reports nothing back)
#   fusion.ekf  the gated EKF of chapter 6 without Furrow's gate lock-out recovery or the blind
#              odometry model; its process noise (eq. 6.8) "experimentally estimated" as the
#              thesis did, from this method's VO on a run of its own
#              (scenarios/thesis_noise_calibration.yaml, scripts/estimate_process_noise.py with
#              1 m stretches; docs/simulator.md, "Error budget"); the thesis prints no values
# Kept as in field_test.yaml (the thesis gives no values): the colour thresholds (the thesis tuned
# its filter to its tag too) and the gate probability.
# Writes ${out}/trajectory.tum (EKF), vo_trajectory.tum (VO alone), stereo_trajectory.tum (station
# alone) and nis.csv.
name: thesis_method_field_test
description: The thesis's method (4.2 KLT + ICR, 5.3 template stereo with trend-line range, 6 EKF)
vars:
  dataset: out/datasets/thesis_field_test
  out: out/thesis_method_field_test
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, servo, groundtruth]}

  # --- Relative localization (thesis 4.2, 4.3.2, 4.4.5) ---
  - id: camera
    include: chains/camera.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, flow: flow.flow}
  - id: flow
    type: vo.klt
    params: {max_features: 200, motion_prior: false, predict_motion: false, edge_mask: false}
    inputs: {image: camera.image}
  - id: motion
    type: vo.icr
    params: {heading: thesis, compensate_scale: false, variance: sample}
    inputs: {flow: camera.flow}
  - id: odometry
    type: vo.odometry
    params: {model: thesis}
    inputs: {displacement: motion.displacement, start: data.groundtruth}

  # --- Absolute localization (thesis 5.3-5.5) ---
  - id: detect
    type: stereo.tag_detect
    params: {hue_min: 345, hue_max: 10, sat_min: 0.8, val_min: 0.12, template_size: 20, position: peak}
    inputs:
      stereo: data.stereo
  - id: match
    type: stereo.match
    params: {max_disparity: 160, row_tolerance: 2, feature: intensity, subpixel: false,
             refine_centroid: false, grow_template: false}
    inputs:
      stereo: data.stereo
      tag: detect.tag
  - id: range_bearing
    type: stereo.range_bearing
    params:
      range_curve: ${dataset}/calib/range_curve.yaml
      focal_px: 700
      cx_px: 319.5
      pan: commanded
      max_range: 15
    inputs:
      tag: match.tag
      servo: data.servo

  # --- Fusion (thesis chapter 6) ---
  - id: ekf
    type: fusion.ekf
    params:
      init: params
      initial_sigma: [0.05, 0.05, 0.02]
      k_ss: 0.28
      k_stheta: 0.26
      k_thetatheta: 0.0
      gate: chi_square
      gate_probability: 0.95
      reinit_after_gated: 0
      blind_speed: 0
      blind_yaw_rate: 0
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
  - id: nis
    type: util.csv_sink
    params: {path: "${out}/nis.csv"}
    inputs:
      in: ekf.nis
