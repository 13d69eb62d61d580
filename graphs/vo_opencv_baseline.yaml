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
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down]}
  - id: camera
    include: chains/camera.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, flow: flow.flow}
  # --- method ---
  - id: flow
    type: vo.opencv_baseline
    inputs: {image: camera.image}
  - id: motion
    type: vo.rigid_motion
    # The vectors follow one similarity exactly: a wide threshold keeps them all, so the fit is
    # plain least squares and its rotation the similarity's (a height change is a scale, not a
    # rotation).
    params: {inlier_threshold: 0.05}
    inputs: {flow: camera.flow}
  # --- end of method ---
  - id: odom
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: odom.pose}
