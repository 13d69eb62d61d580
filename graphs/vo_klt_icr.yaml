# Visual odometry, feature tracking + ICR heading (thesis 4.2, 4.2.1, 4.2.2, 4.3.2):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> ground
# projection (m, body frame) -> vehicle motion -> dead reckoning -> ${out}/trajectory.tum.
# The vo_*.yaml graphs differ only in the method nodes between `camera` and `odom`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_rigid.yaml
# (graphs/field_test.yaml and the other systems include this method as graphs/chains/vo_klt_icr.yaml.)
# Undistortion, ground projection and the camera mounting are graphs/chains/camera.yaml's,
# included as `camera`. The mounting is read from the dataset's dataset.yaml (`cameras.down`,
# written by `furrow sim`, `furrow import` and io.record), so a recording replays with its own
# geometry; --var overrides (--var camera.height=0.55). Only when dataset.yaml does not exist
# (furrow check without data) are the simulator's tractor values used, with a note on stderr
# (docs/dataset.md "Geometry").
name: vo_klt_icr
description: KLT feature tracking + ICR heading, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_icr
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
    type: vo.icr
    params: {heading: bisector}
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
