# The tractor's half of graphs/field_test.yaml (thesis 7.1: the stereo station runs on a second
# computer at the field corner and its fixes reach the tractor over a radio link): downward-camera
# KLT visual odometry fused in the gated EKF with the range-bearing fixes that graphs/station.yaml
# publishes, received here by io.subscribe (docs/network.md).
#
#   furrow run graphs/station.yaml --var dataset=D --var out=O/station --var fix_subscribers=1 \
#       --var calibration=D/calib/stereo.yaml &        # on the station (or in another shell)
#   furrow run graphs/tractor.yaml --var dataset=D --var out=O --var station=tcp://STATION:5560 \
#       --var station_time=tcp://STATION:5561
#
# In replay mode (the default) the two processes give field_test.yaml's trajectory.tum byte for
# byte (tests/plugins/io/test_split_graphs.cpp). In live mode (--mode live) fix stamps are moved to
# this machine's clock by the estimated clock offset, and while the link is lost the EKF runs on
# odometry alone (its covariance grows) until fixes come back.
# Writes ${out}/trajectory.tum (EKF), ${out}/vo_trajectory.tum (VO alone) and ${out}/nis.csv; the
# link's counters (link_lost, link_recovered, gaps, decode_errors, ...) are in --stats, and
# fixes.diagnostics carries them as Diagnostics packets for a consumer (e.g. a controller).
name: tractor
description: KLT + ICR visual odometry fused with range-bearing fixes received from the station
vars:
  dataset: out/datasets/field_test
  out: out/tractor
  # The station's io.publish (graphs/station.yaml): data and clock-sync addresses.
  station: tcp://localhost:5560
  station_time: tcp://localhost:5561
nodes:
  - id: data
    type: capture.dataset
    # Only the tractor's own streams: the stereo pairs are the station's.
    params: {path: "${dataset}", require: [down, groundtruth], streams: [down, groundtruth]}

  # --- Relative localization: as graphs/field_test.yaml ---
  - id: down
    include: chains/vo_klt_icr.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, start: data.groundtruth}

  # --- Absolute localization: the station's fixes over the radio link ---
  - id: fixes
    type: io.subscribe
    params:
      endpoint: ${station}
      time_endpoint: ${station_time}
      type: RangeBearing
      link_timeout: 1.0

  # --- Fusion (thesis chapter 6), as graphs/field_test.yaml ---
  - id: ekf
    type: fusion.ekf
    params:
      init: params
      initial_sigma: [0.05, 0.05, 0.02]
      gate: chi_square
      gate_probability: 0.95
    inputs:
      increment: down.increment
      fix: fixes.out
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
  - id: nis
    type: util.csv_sink
    params: {path: "${out}/nis.csv"}
    inputs:
      in: ekf.nis
