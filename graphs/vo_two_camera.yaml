# Visual odometry with two cameras (thesis 4.4, 4.4.5): downward and forward-tilted cameras each
# tracked with KLT, projected to the ground (4.4.3, eq. 4.7-4.9) and turned into a body motion by
# the ICR (4.2.2); the two motions are fused by inverse variance (4.4.4, eq. 4.10), then dead
# reckoning -> ${out}/trajectory.tum. Same skeleton as the single-camera vo_*.yaml graphs.
# The cameras are graphs/chains/camera.yaml, included as `down` and `front`. Their mounting is
# read from the dataset's dataset.yaml (`cameras.down`, `cameras.front`), so a recording replays
# with its own geometry; --var overrides (--var front.tilt=0.33). Only when dataset.yaml does not
# exist are the simulator's tractor and forward presets used, with a note.
# Needs a dataset with both `down` and `front` streams recorded at the same stamps.
name: vo_two_camera
description: Downward + forward-tilted KLT/ICR visual odometry fused by inverse variance
vars:
  dataset: out/datasets/two_camera
  out: out/vo_two_camera
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, front]}
  - id: down
    include: chains/camera.yaml
    vars: {dataset: "${dataset}", camera: down}
    inputs: {image: data.down, flow: flow.flow}
  - id: front
    include: chains/camera.yaml
    # The simulator's forward preset where dataset.yaml does not exist; no ground beyond 6 m.
    vars: {dataset: "${dataset}", camera: front, default_height: "1.0", default_ahead: "0.9", default_tilt: "0.3217505544"}
    params: {project.max_range: 6.0}
    inputs: {image: data.front, flow: front_flow.flow}
  # --- method ---
  - id: flow
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: down.image}
  - id: down_motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: down.flow}
  - id: front_flow
    type: vo.klt
    params: {max_features: 300}
    inputs: {image: front.image}
  - id: front_motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: front.flow}
  - id: motion
    type: vo.camera_fusion
    inputs: {a: down_motion.displacement, b: front_motion.displacement}
  # --- end of method ---
  - id: odom
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: odom.pose}
