# The onboard chain rehearsed on a recording: graphs/field_test.yaml (KLT + ICR VO, stereo
# station, gated EKF) followed by the path follower and the actuator sink, as
# graphs/tractor_live.yaml runs them on the vehicle, with the actuator frames written to a file.
# Run in live mode, the recording plays at its recorded pace and every packet is stamped with
# CLOCK_MONOTONIC when it leaves capture.dataset (restamp), as a camera would stamp it, so
# actuation.sink measures the latency from a frame entering the graph to the actuator frame that
# answers it leaving the node (counters latency_p50_us / latency_p99_us in --stats):
#
#   furrow sim scenarios/small_default.yaml --out /tmp/sd
#   furrow run graphs/field_test_onboard.yaml --mode live --var dataset=/tmp/sd --var out=/tmp/o --stats
#
# bench/bench_onboard_latency.cpp runs exactly this (docs/performance.md). In replay mode
# (--var restamp=none) it is deterministic like every graph; the controller then steers against
# a recording it cannot influence, so only the timing and the frames are meaningful, not the
# path it would have driven (graphs/closed_loop_sim.yaml closes that loop).
name: field_test_onboard
description: field_test.yaml + path follower + actuator sink (dry run), for onboard latency
vars:
  dataset: out/datasets/small_default
  out: out/field_test_onboard
  restamp: monotonic
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, stereo, groundtruth], restamp: "${restamp}"}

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

  # --- Control and actuation, as graphs/tractor_live.yaml ---
  - id: controller
    type: control.path_follower
    # A long first pass from the recording's start: the follower keeps driving (not done).
    params: {start_pose: [2.0, 3.0, 0.3], pass_length: 100.0, passes: 1}
    inputs: {pose: ekf.pose}
  - id: actuators
    type: actuation.sink
    params:
      dry_run: ${out}/actuator_frames.bin
      period_ms: 50
      watchdog_ms: 250
      clear_commands: 1
      stamp_clock: monotonic
    inputs:
      command: controller.command
      pose: ekf.pose
