# Visual odometry, feature tracking + ground-plane homography (thesis 4.2, 4.2.1, 4.3.2; issue 15):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> vehicle motion
# from the frame pair's ground homography, decomposed with the ground normal into the camera's
# rotation (heading = the rotation about the vertical, so roll and pitch do not enter it) and its
# translation over the height (the height change measured and tracked) -> dead reckoning ->
# ${out}/trajectory.tum. For a camera that tilts (uneven soil, a flying camera) or changes height.
# Against vo_klt_icr.yaml it replaces `project` + `motion` by the one node `motion`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_homography.yaml
# Camera mounting (defaults: the simulator's tractor preset, dataset.yaml `cameras.down`):
#   --var down_height=0.60 --var down_ahead=0.75
name: vo_klt_homography
description: KLT feature tracking + ground-plane homography (tilt and height change), downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_homography
  down_height: "0.60"
  down_ahead: "0.75"
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down]}
  - id: undistort
    type: undistort
    params: {calibration: "${dataset}/calib/down.yaml", width: 320, height: 240}
    inputs: {in: data.down}
  # --- method ---
  - id: flow
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: undistort.out}
  - id: motion
    type: vo.homography
    params: {calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}"}
    inputs: {flow: flow.flow}
  # --- end of method ---
  - id: odom
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: odom.pose}
