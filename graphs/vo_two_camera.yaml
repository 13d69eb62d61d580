# Visual odometry with two cameras (thesis 4.4, 4.4.5): downward and forward-tilted cameras each
# tracked with KLT, projected to the ground (4.4.3, eq. 4.7-4.9) and turned into a body motion by
# the ICR (4.2.2); the two motions are fused by inverse variance (4.4.4, eq. 4.10), then dead
# reckoning -> ${out}/trajectory.tum. Same skeleton as the single-camera vo_*.yaml graphs.
# Camera mounting (defaults: the simulator's tractor and forward presets, dataset.yaml `cameras`):
#   --var down_height=0.60 --var down_ahead=0.75
#   --var front_height=1.0 --var front_ahead=0.9 --var front_tilt=0.3217505544  (atan(1 / 3))
# Needs a dataset with both `down` and `front` streams recorded at the same stamps.
name: vo_two_camera
description: Downward + forward-tilted KLT/ICR visual odometry fused by inverse variance
vars:
  dataset: out/datasets/two_camera
  out: out/vo_two_camera
  down_height: "0.60"
  down_ahead: "0.75"
  front_height: "1.0"
  front_ahead: "0.9"
  front_tilt: "0.3217505544"
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down, front]}
  - id: undistort
    type: undistort
    params: {calibration: "${dataset}/calib/down.yaml", width: 320, height: 240}
    inputs: {in: data.down}
  - id: front_undistort
    type: undistort
    params: {calibration: "${dataset}/calib/front.yaml", width: 320, height: 240}
    inputs: {in: data.front}
  # --- method ---
  - id: flow
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: undistort.out}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}"}
    inputs: {flow: flow.flow}
  - id: down_motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: project.flow}
  - id: front_flow
    type: vo.klt
    params: {max_features: 300}
    inputs: {image: front_undistort.out}
  - id: front_project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/front.yaml", height: "${front_height}", ahead: "${front_ahead}", tilt: "${front_tilt}", max_range: 6.0}
    inputs: {flow: front_flow.flow}
  - id: front_motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: front_project.flow}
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
