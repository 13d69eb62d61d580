# The whole system in a closed loop, in simulation (issue #9; thesis 3.1-3.3, 4, 5, 6, 7.1): the
# power-tiller model drives a tilling pattern, steered by control.path_follower from the EKF pose
# only; the EKF fuses downward-camera KLT visual odometry with stereo-station range-bearing fixes,
# both computed from images rendered from the model's ground truth.
#
#   sim.power_tiller -> sim.camera (down) -> undistort -> vo.klt -> vo.ground_projection -> vo.icr
#     -> vo.odometry -> fusion.ekf <- stereo.range_bearing <- stereo.match <- stereo.tag_detect
#     <- sim.stereo_station <- sim.power_tiller;  fusion.ekf -> control.path_follower
#     -> sim.power_tiller (command and done: feedback edges; replay runs them in lockstep);
#   stereo.match -> stereo.servo_tracker -> sim.stereo_station (the pan platform of thesis 5.2 in
#     its own loop: the station sees the ball only where the tracker has turned it, and the
#     bearing uses the pan angle the servo model applied)
#
# Calibration: the VO and stereo nodes read calibration files, as on the real tractor. `furrow sim`
# writes them for the simulated sensors; scenarios/closed_loop_calib.yaml has this graph's
# sensors (keep the two in step), so generate once and point ${calib} at its calib/ folder:
#
#   furrow sim scenarios/closed_loop_calib.yaml --out out/datasets/closed_loop_calib
#   furrow run graphs/closed_loop_sim.yaml --var out=out/closed_loop --stats
#
# Default: the thesis's field (7.1), 6 passes of 8 m, 1.5 m apart, from (1, 1) along world x,
# first headland turn to the left; a smaller run: --var passes=3. The run ends 2 s after the
# controller reports the pattern complete (sim `end` input; time to brake and stand still), or
# at ${duration} s if it never does.
# Writes under ${out}: trajectory.tum (EKF), groundtruth.tum (model), vo_trajectory.tum (VO alone),
# cross_track.csv and segment.csv (the controller's own log: cross-track against the current
# segment on the estimated pose, and the segment index), cross_track_true.csv / .yaml and
# cross_track_est.csv / .yaml (cross-track on the passes of the true and of the estimated pose,
# the .yaml with RMS, max and completed), nis.csv, servo_frames.bin (the Maestro frames the
# tracker sent). docs/control.md has the measured numbers.
name: closed_loop_sim
description: power-tiller model + rendered sensors + VO/stereo EKF + clutch-and-brake path follower
vars:
  out: out/closed_loop
  calib: out/datasets/closed_loop_calib/calib
  passes: "6"
  pass_length: "8.0"
  pass_spacing: "1.5"
  turn: left
  x0: "1.0"
  y0: "1.0"
  theta0: "0.0"
  duration: "200"
nodes:
  # --- The vehicle (thesis 3.3), driven by the controller through feedback edges ---
  - id: tiller
    type: sim.power_tiller
    params: {rate_hz: 30, duration_s: "${duration}", x: "${x0}", y: "${y0}", theta: "${theta0}",
             end_delay_s: 2.0}
    inputs:
      command: {from: controller.command, feedback: true}
      end: {from: controller.done, feedback: true}

  # --- Synthetic sensors from the model's ground truth (same settings as the calib scenario) ---
  - id: down_camera
    type: sim.camera
    params: {preset: tractor, width: 320, height: 240, texture: procedural, seed: 3}
    inputs: {state: tiller.state}
  - id: station
    type: sim.stereo_station
    params: {rate_hz: 5, width: 640, height: 480, focal_px: 700, baseline_m: 0.40,
             mount_height_m: 1.0, lag_s: 0.2, seed: 7}
    inputs:
      groundtruth: tiller.groundtruth
      servo: {from: tracker.servo, feedback: true}

  # --- Relative localization: graphs/chains/vo_klt_icr.yaml, as graphs/field_test.yaml (thesis
  # 4.2-4.3); calibration and camera mounting from the calibration dataset's calib/ and
  # dataset.yaml (its sensors are this graph's) ---
  - id: down
    include: chains/vo_klt_icr.yaml
    vars: {dataset: "${calib}/.."}
    params: {odometry.initial_pose: ["${x0}", "${y0}", "${theta0}"]}
    inputs: {image: down_camera.image}

  # --- Absolute localization: graphs/chains/station.yaml on the simulated station (chapter 5) ---
  - id: stereo
    include: chains/station.yaml
    vars: {calibration: "${calib}/stereo.yaml"}
    inputs: {stereo: station.stereo, servo: station.servo}

  # --- Fusion (thesis chapter 6); the start pose is the planned one, not the ground truth ---
  - id: tracker
    type: stereo.servo_tracker
    params: {dry_run: "${out}/servo_frames.bin", focal_px: 700, cx_px: 319.5}
    inputs:
      tag: stereo.tag
  - id: ekf
    type: fusion.ekf
    params:
      init: params
      initial_pose: ["${x0}", "${y0}", "${theta0}"]
      initial_sigma: [0.05, 0.05, 0.02]
      gate: chi_square
      gate_probability: 0.95
    inputs:
      increment: down.increment
      fix: stereo.fix

  # --- Control (thesis 3.1-3.2, 7.1): on the estimated pose only ---
  - id: controller
    type: control.path_follower
    params:
      start_pose: ["${x0}", "${y0}", "${theta0}"]
      pass_length: "${pass_length}"
      pass_spacing: "${pass_spacing}"
      passes: "${passes}"
      turn: "${turn}"
    inputs: {pose: ekf.pose}

  # --- Scoring: cross-track on the passes, true pose and estimated pose (same pattern vars) ---
  - id: cross_track_true
    type: control.cross_track
    params:
      start_pose: ["${x0}", "${y0}", "${theta0}"]
      pass_length: "${pass_length}"
      pass_spacing: "${pass_spacing}"
      passes: "${passes}"
      turn: "${turn}"
      summary_path: "${out}/cross_track_true.yaml"
    inputs: {pose: tiller.groundtruth, segment: controller.segment}
  - id: cross_track_est
    type: control.cross_track
    params:
      start_pose: ["${x0}", "${y0}", "${theta0}"]
      pass_length: "${pass_length}"
      pass_spacing: "${pass_spacing}"
      passes: "${passes}"
      turn: "${turn}"
      summary_path: "${out}/cross_track_est.yaml"
    inputs: {pose: ekf.pose, segment: controller.segment}

  # --- Outputs ---
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: ekf.pose}
  - id: groundtruth
    type: io.tum_sink
    params: {path: "${out}/groundtruth.tum"}
    inputs: {pose: tiller.groundtruth}
  - id: vo_trajectory
    type: io.tum_sink
    params: {path: "${out}/vo_trajectory.tum"}
    inputs: {pose: down.pose}
  - id: controller_cross_track
    type: util.csv_sink
    params: {path: "${out}/cross_track.csv"}
    inputs: {in: controller.cross_track}
  - id: controller_segment
    type: util.csv_sink
    params: {path: "${out}/segment.csv"}
    inputs: {in: controller.segment}
  - id: true_cross_track
    type: util.csv_sink
    params: {path: "${out}/cross_track_true.csv"}
    inputs: {in: cross_track_true.cross_track}
  - id: est_cross_track
    type: util.csv_sink
    params: {path: "${out}/cross_track_est.csv"}
    inputs: {in: cross_track_est.cross_track}
  - id: nis
    type: util.csv_sink
    params: {path: "${out}/nis.csv"}
    inputs: {in: ekf.nis}
