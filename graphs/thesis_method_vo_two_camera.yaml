# The thesis's two-camera visual odometry (4.4, 4.4.5; Table 4.1) as the thesis describes it, none
# of Furrow's improvements: downward and forward-tilted cameras each tracked by plain pyramidal LK
# (no motion prior, no constant-velocity prediction, no illumination-edge mask), projected to the
# ground (eq. 4.7-4.9), heading from the median ICR as chord / distance (4.2.2, no scale
# compensation) with the per-frame spread as variance, fused by inverse variance (eq. 4.10), eq. 4.6.
# For the loop-closing replication on scenarios/thesis_loop_*.yaml (the rover: downward camera 0.50 m
# high, 0.15 m behind the axle, read from the dataset's dataset.yaml by graphs/chains/camera.yaml;
# experiments/thesis_loops.yaml). Same skeleton as
# graphs/vo_two_camera.yaml:
#   diff graphs/vo_two_camera.yaml graphs/thesis_method_vo_two_camera.yaml
name: thesis_method_vo_two_camera
description: The thesis two-camera VO (4.4.5) - plain LK, thesis ICR heading, eq. 4.10, eq. 4.6
vars:
  dataset: out/datasets/thesis_loop_textured
  out: out/thesis_method_vo_two_camera
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, front]}
  - id: down
    include: chains/camera.yaml
    # The rover where dataset.yaml does not exist.
    vars: {dataset: "${dataset}", camera: down, default_height: "0.50", default_ahead: "-0.15"}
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
    params: {max_features: 200, motion_prior: false, predict_motion: false, edge_mask: false}
    inputs: {image: down.image}
  - id: down_motion
    type: vo.icr
    params: {heading: thesis, compensate_scale: false, variance: sample}
    inputs: {flow: down.flow}
  - id: front_flow
    type: vo.klt
    params: {max_features: 300, motion_prior: false, predict_motion: false, edge_mask: false}
    inputs: {image: front.image}
  - id: front_motion
    type: vo.icr
    params: {heading: thesis, compensate_scale: false, variance: sample}
    inputs: {flow: front.flow}
  - id: motion
    type: vo.camera_fusion
    inputs: {a: down_motion.displacement, b: front_motion.displacement}
  # --- end of method ---
  - id: odom
    type: vo.odometry
    params: {model: thesis}
    inputs: {displacement: motion.displacement, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: odom.pose}
