# Stereo station on live cameras (thesis 5.2, 7.1): two USB cameras on the pan platform at the
# field corner, rectified with a `furrow calibrate stereo` file, the pan servo driven through a
# Pololu Maestro. Same chain as graphs/station.yaml, but the bearing uses the tracker's own
# estimate of the applied pan angle instead of a recorded one.
#
#   furrow run graphs/station_live.yaml --mode live --var calibration=calib/stereo.yaml \
#       --var servo=/dev/ttyACM0 --var out=out/station_live
#
# The fixes go to the tractor over the network (io.publish on ${fix_endpoint}, docs/network.md),
# on the radio's interface only (never every interface), encrypted and authenticated with CURVE:
# the station proves itself with ${keys}/station.key and serves only the holder of
# ${keys}/tractor.key (keys from `furrow-keygen station|tractor --dir /etc/furrow/keys`,
# docs/deploy.md).
# Edges from the cameras are `latest`: a slow frame never queues up stale pairs (drops are
# counted in --stats). Ctrl-C stops the cameras, flushes the CSV and closes the servo port.
name: station_live
description: Live stereo station - V4L2 pair, rectification, red-ball tracking with the pan servo
vars:
  calibration: calib/stereo.yaml
  left: "0"
  right: "1"
  servo: /dev/ttyACM0
  # The tractor's io.subscribe connects here (graphs/tractor_live.yaml, docs/network.md): the
  # interface of the radio link (or its address); the sockets bind nothing else.
  radio_interface: wlan0
  fix_endpoint: tcp://${radio_interface}:5560
  fix_time_endpoint: tcp://${radio_interface}:5561
  keys: /etc/furrow/keys
  out: out/station_live
nodes:
  - id: cameras
    type: capture.stereo_camera
    params: {left_device: "${left}", right_device: "${right}", width: 640, height: 480, fps: 15}
  - id: rectify
    type: stereo.rectify
    params: {calibration: "${calibration}", write_calibration: "${out}/rectified.yaml"}
    inputs:
      in: {from: cameras.pair, queue: latest}
  # graphs/chains/station.yaml. Real cameras and the tracker's estimate of the applied pan angle,
  # not the simulator's exact one: the conservative noise (0.25 px disparity, 0.5 px column,
  # 0.005 rad = 0.3 deg of hobby servo positioning error) until this rig is characterized
  # (docs/fusion.md "Noise model"; the EKF's NIS monitor says when it is off).
  - id: stereo
    include: chains/station.yaml
    vars: {calibration: "${out}/rectified.yaml", detect_queue: latest}
    params: {range_bearing.sigma_disparity: 0.25, range_bearing.sigma_u: 0.5,
             range_bearing.sigma_pan: 0.005, range_bearing.max_range: 40}
    inputs: {stereo: rectify.out, servo: tracker.servo}
  - id: tracker
    type: stereo.servo_tracker
    params: {device: "${servo}", dry_run: "${out}/servo_frames.bin"}
    inputs:
      tag: stereo.tag
  - id: range_csv
    type: util.csv_sink
    params: {path: "${out}/range_bearing.csv"}
    inputs:
      in: stereo.fix
  - id: publish
    type: io.publish
    doc: the fixes for the tractor's EKF (graphs/tractor_live.yaml); live mode drops, never blocks
    params:
      endpoint: "${fix_endpoint}"
      time_endpoint: "${fix_time_endpoint}"
      security: curve
      curve_key: ${keys}/station.key
      curve_clients: ${keys}/tractor.pub
    inputs:
      in: stereo.fix
