# Stereo station (thesis chapter 5, field test 7.1): the red ball on the tractor seen by the
# rotatable stereo pair at the field corner (world origin). Per pair: tag detection in the right
# image -> scan-line match in the left image -> range and bearing with covariance; the pan
# tracker runs in dry-run mode on replayed data (the recorded servo angle is what the pair saw).
#
#   furrow run graphs/station.yaml --var dataset=DATASET --var out=OUT
#
# Writes ${out}/trajectory.tum (the tag position of every valid fix, eq. 5.13),
# ${out}/range_bearing.csv (one line per pair) and ${out}/servo_frames.bin (the Maestro
# frames the tracker would have sent). For live use set tracker.device (e.g. /dev/ttyACM0) and
# feed the station's servo input from tracker.servo instead of the recording.
#
# The fixes also go out on the network (io.publish, docs/network.md) to graphs/tractor.yaml on
# ${fix_endpoint} and the clock-sync socket ${fix_time_endpoint}. By default both bind loopback
# ports the OS picks (tcp://127.0.0.1:*), so the graph runs standalone and any number of runs
# (furrow ab --jobs N) never collide; for the tractor give fixed ones. For a split replay that
# must give graphs/field_test.yaml's estimate exactly, make the publisher wait for the tractor and
# use the dataset's calibration, as field_test.yaml does:
#   furrow run graphs/station.yaml --var dataset=D --var out=O --var fix_subscribers=1 \
#       --var calibration=D/calib/stereo.yaml --var fix_endpoint=tcp://*:5560 \
#       --var fix_time_endpoint=tcp://*:5561
name: station
description: Stereo station - red-ball detection, scan-line matching, range/bearing (thesis 5.1-5.5)
vars:
  dataset: out/sim/station
  out: out/station
  # OpenCV FileStorage stereo calibration (P1/P2 or camera_matrix + baseline); empty = the
  # station defaults below (f 700 px, B 0.40 m, rectified 640x480).
  calibration: ""
  # Where the range-bearing fixes are published (ZeroMQ bind addresses; ipc:///tmp/f works too).
  # Default: loopback, port chosen by the OS (standalone and parallel runs); tractor: tcp://*:5560.
  fix_endpoint: "tcp://127.0.0.1:*"
  fix_time_endpoint: "tcp://127.0.0.1:*"
  # Subscribers the publisher waits for before its first fix (replay of a split graph: 1).
  fix_subscribers: "0"
nodes:
  - id: capture
    type: capture.dataset
    # Only the station's own streams: decoding the tractor's down frames too would cost more
    # than the whole station chain.
    params:
      path: ${dataset}
      require: [stereo, servo]
      streams: [stereo, servo]
  # graphs/chains/station.yaml; the station defaults pinned (the node's own, used only without a
  # calibration file).
  - id: stereo
    include: chains/station.yaml
    vars: {calibration: "${calibration}"}
    params: {range_bearing.focal_px: 700, range_bearing.cx_px: 319.5, range_bearing.baseline_m: 0.40,
             range_bearing.sigma_disparity: 0.15, range_bearing.max_range: 40}
    inputs: {stereo: capture.stereo, servo: capture.servo}
  - id: tracker
    type: stereo.servo_tracker
    params:
      dry_run: ${out}/servo_frames.bin
      focal_px: 700
      cx_px: 319.5
    inputs:
      tag: stereo.tag
  - id: range_csv
    type: util.csv_sink
    params:
      path: ${out}/range_bearing.csv
    inputs:
      in: stereo.fix
  # The station's own estimate of the tractor position (eq. 5.13), per the graphs' convention a
  # pose estimate goes to ${out}/trajectory.tum (what furrow eval / furrow ab read).
  - id: position
    type: fusion.fix_position
    inputs:
      fix: stereo.fix
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs:
      pose: position.pose
  - id: publish
    type: io.publish
    doc: the fixes for the tractor's EKF (graphs/tractor.yaml), docs/network.md
    params:
      endpoint: ${fix_endpoint}
      time_endpoint: ${fix_time_endpoint}
      wait_subscribers: ${fix_subscribers}
    inputs:
      in: stereo.fix
