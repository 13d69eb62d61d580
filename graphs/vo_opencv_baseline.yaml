# The plain OpenCV visual odometry, as a graph, so the Furrow chains are measured against it on
# the same frames (docs/vo.md "Real recording"): per frame pair goodFeaturesToTrack +
# calcOpticalFlowPyrLK + estimateAffinePartial2D (vo.opencv_baseline), the similarity sampled as a
# grid of vectors -> ground projection (m, body frame) -> least-squares rigid fit, whose rotation
# is the similarity's -> dead reckoning -> ${out}/trajectory.tum. The skeleton and the camera
# mounting (read from the dataset's dataset.yaml) are the vo_*.yaml graphs':
#   diff graphs/vo_klt_rigid.yaml graphs/vo_opencv_baseline.yaml
name: vo_opencv_baseline
description: Plain OpenCV VO baseline (GFTT + LK + estimateAffinePartial2D), downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_opencv_baseline
  down_height: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.2, default: "0.60"}
  down_ahead: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.0, default: "0.75"}
  down_lateral: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.1, default: "0"}
  down_tilt: {from: "${dataset}/dataset.yaml", key: cameras.down.pitch_down_rad, default: "1.5707963267948966"}
  down_yaw: {from: "${dataset}/dataset.yaml", key: cameras.down.yaw_rad, default: "0"}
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
    type: vo.opencv_baseline
    inputs: {image: undistort.out}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}", lateral: "${down_lateral}", tilt: "${down_tilt}", yaw: "${down_yaw}"}
    inputs: {flow: flow.flow}
  - id: motion
    type: vo.rigid_motion
    # The vectors follow one similarity exactly: a wide threshold keeps them all, so the fit is
    # plain least squares and its rotation the similarity's (a height change is a scale, not a
    # rotation).
    params: {inlier_threshold: 0.05}
    inputs: {flow: project.flow}
  # --- end of method ---
  - id: odom
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: odom.pose}
