# Visual odometry with two cameras (thesis 4.4, 4.4.5): downward and forward-tilted cameras each
# tracked with KLT, projected to the ground (4.4.3, eq. 4.7-4.9) and turned into a body motion by
# the ICR (4.2.2); the two motions are fused by inverse variance (4.4.4, eq. 4.10), then dead
# reckoning -> ${out}/trajectory.tum. Same skeleton as the single-camera vo_*.yaml graphs.
# Camera mounting: read from the dataset's dataset.yaml (`cameras.down`, `cameras.front`), so a
# recording replays with its own geometry; --var overrides (--var front_tilt=0.33). Only when
# dataset.yaml does not exist are the simulator's tractor and forward presets used, with a note.
# Needs a dataset with both `down` and `front` streams recorded at the same stamps.
name: vo_two_camera
description: Downward + forward-tilted KLT/ICR visual odometry fused by inverse variance
vars:
  dataset: out/datasets/two_camera
  out: out/vo_two_camera
  down_height: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.2, default: "0.60"}
  down_ahead: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.0, default: "0.75"}
  down_lateral: {from: "${dataset}/dataset.yaml", key: cameras.down.position_body.1, default: "0"}
  down_tilt: {from: "${dataset}/dataset.yaml", key: cameras.down.pitch_down_rad, default: "1.5707963267948966"}
  down_yaw: {from: "${dataset}/dataset.yaml", key: cameras.down.yaw_rad, default: "0"}
  front_height: {from: "${dataset}/dataset.yaml", key: cameras.front.position_body.2, default: "1.0"}
  front_ahead: {from: "${dataset}/dataset.yaml", key: cameras.front.position_body.0, default: "0.9"}
  front_lateral: {from: "${dataset}/dataset.yaml", key: cameras.front.position_body.1, default: "0"}
  front_tilt: {from: "${dataset}/dataset.yaml", key: cameras.front.pitch_down_rad, default: "0.3217505544"}
  front_yaw: {from: "${dataset}/dataset.yaml", key: cameras.front.yaw_rad, default: "0"}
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
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}", lateral: "${down_lateral}", tilt: "${down_tilt}", yaw: "${down_yaw}"}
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
    params: {model: pinhole, calibration: "${dataset}/calib/front.yaml", height: "${front_height}", ahead: "${front_ahead}", lateral: "${front_lateral}", tilt: "${front_tilt}", yaw: "${front_yaw}", max_range: 6.0}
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
