# The tractor's onboard graph (thesis 7.1, 3.1-3.2): the downward web camera -> KLT + ICR visual
# odometry -> gated EKF with the station's range-bearing fixes received over the network ->
# path follower (tilling pattern, clutch-and-brake steering) -> actuator frames on the XBee
# serial line. This is the graph to freeze and run at boot (docs/deploy.md):
#
#   furrow freeze graphs/tractor_live.yaml --var calibration=/etc/furrow/calib/down.yaml \
#       --var station=tcp://station:5560 --var station_time=tcp://station:5561 \
#       --var radio=/dev/ttyUSB0 --var out=/var/lib/furrow/out -o /etc/furrow/graphs/tractor.yaml
#   sudo systemctl enable --now furrow@tractor
#
# Safety (docs/actuation.md): actuation.sink sends the safe state (main clutch out, brake on) until
# fresh commands arrive, on a 250 ms command timeout, whenever the EKF flags its pose degraded
# (no fix for max_time_without_fix, position sigma too large, a run of gated fixes), on a serial
# error, while the receiver does not acknowledge (a stalled line) and when the graph stops for any
# reason. Every frame is valid for 200 ms: whatever kills this process, the tractor's receiver
# applies the safe state by itself at most 200 ms after the last frame, and never applies one
# that arrived late. While the station link is lost the EKF runs on
# odometry alone with growing covariance, and the path follower stops the vehicle once that
# covariance makes the pose degraded. The station's graph is graphs/station_live.yaml plus an
# io.publish of its range (see graphs/station.yaml).
#
# The start pose: the tractor is placed at the start of the first pass (start_pose), facing along
# it; the EKF starts there with initial_sigma and the first fixes correct it.
#
# The station link is encrypted and authenticated (CURVE): fixes are taken only from the holder
# of the station's secret key; ${keys}/tractor.key identifies this tractor to the station (keys
# from `furrow-keygen`, docs/deploy.md).
# Set `radio` to a file path and `dry_run` to it to rehearse without the vehicle:
#   --set actuators.device= --set actuators.dry_run=/tmp/frames.bin
name: tractor_live
description: Onboard - live downward camera, KLT VO, EKF with station fixes, path follower, actuators
vars:
  camera: "0"
  calibration: calib/down.yaml
  # The camera's mounting on this vehicle (body frame, m; docs/dataset.md "Geometry").
  down_height: "0.60"
  down_ahead: "0.75"
  station: tcp://station:5560
  station_time: tcp://station:5561
  radio: /dev/ttyUSB0
  baud: "9600"
  keys: /etc/furrow/keys
  out: out/tractor_live
nodes:
  - id: camera
    type: capture.camera
    params: {device: "${camera}", camera: down, width: 640, height: 480, fps: 30, grey: true}

  # --- Relative localization (thesis 4.2, 4.3.2): graphs/chains/vo_klt_icr.yaml, as
  # graphs/vo_klt_icr.yaml. No dataset on the vehicle: calibration and mounting are this graph's. ---
  - id: down
    include: chains/vo_klt_icr.yaml
    vars:
      dataset: ""
      camera.calibration: "${calibration}"
      camera.height: "${down_height}"
      camera.ahead: "${down_ahead}"
      camera.lateral: "0"
      camera.tilt: "1.5707963267948966"
      camera.yaw: "0"
      # A slow frame must never queue stale images in front of the controller: drops are counted.
      camera.queue: latest
    params: {odometry.initial_pose: [1.0, 1.0, 0.0]}
    inputs: {image: camera.image}

  # --- Absolute localization: the station's fixes over the radio link (docs/network.md) ---
  - id: fixes
    type: io.subscribe
    # end_on_eos false: a station restart is a lost link to wait out, not the end of the fixes.
    params:
      endpoint: "${station}"
      time_endpoint: "${station_time}"
      type: RangeBearing
      link_timeout: 1.0
      end_on_eos: false
      security: curve
      curve_key: ${keys}/tractor.key
      curve_server_key: ${keys}/station.pub

  # --- Fusion (thesis chapter 6) ---
  - id: ekf
    type: fusion.ekf
    params:
      init: params
      initial_pose: [1.0, 1.0, 0.0]
      # Real ground, not the simulator's: the conservative drift (5 cm after 1 m) until this
      # camera's odometry is characterized on its own recordings (docs/fusion.md "Noise model").
      k_ss: 2.5e-3
      k_stheta: 1e-3
      k_thetatheta: 2.5e-3
      initial_sigma: [0.05, 0.05, 0.02]
      gate: chi_square
      gate_probability: 0.95
    inputs:
      increment: down.increment
      fix: fixes.out

  # --- Control and actuation (thesis 3.1-3.2) ---
  - id: controller
    type: control.path_follower
    params: {start_pose: [1.0, 1.0, 0.0], pass_length: 8.0, pass_spacing: 1.5, passes: 6, gear: 3}
    inputs: {pose: ekf.pose}
  - id: actuators
    type: actuation.sink
    # validity_ms: the receiver stops the tractor by itself this long after the last frame;
    # ack: required: driving frames only while the receiver acknowledges every frame.
    params: {device: "${radio}", baud: "${baud}", period_ms: 50, watchdog_ms: 250, validity_ms: 200, ack: required, ack_timeout_ms: 200}
    inputs:
      command: controller.command
      pose: ekf.pose

  # --- Logs ---
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: ekf.pose}
  - id: cross_track
    type: util.csv_sink
    params: {path: "${out}/cross_track.csv"}
    inputs: {in: controller.cross_track}
