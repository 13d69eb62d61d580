# Visual odometry, feature tracking + robust rigid fit (thesis 4.2, 4.2.1, 4.3.2; A/B of 4.2.2):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> ground
# projection (m, body frame) -> vehicle motion -> dead reckoning -> ${out}/trajectory.tum.
# The vo_*.yaml graphs differ only in the method nodes between `camera` and `odom`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_rigid.yaml
# Undistortion, ground projection and the camera mounting (read from the dataset's dataset.yaml)
# are graphs/chains/camera.yaml's, included as `camera`: --var camera.height=0.55 overrides the
# mounting, --set camera.undistort.width=640 the frame size (docs/graph_yaml.md "Subgraphs").
name: vo_klt_rigid
description: KLT feature tracking + RANSAC rigid motion, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_rigid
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
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: camera.image}
  - id: motion
    type: vo.rigid_motion
    params: {inlier_threshold: 0.002}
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
