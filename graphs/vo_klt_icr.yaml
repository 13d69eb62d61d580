# Visual odometry, feature tracking + ICR heading (thesis 4.2, 4.2.1, 4.2.2, 4.3.2):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> ground
# projection (m, body frame) -> vehicle motion -> dead reckoning -> ${out}/trajectory.tum.
# The four vo_*.yaml graphs differ only in the method nodes between `undistort` and `odom`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_rigid.yaml
# Camera mounting: read from the dataset's dataset.yaml (`cameras.down`, written by `furrow sim`,
# `furrow import` and io.record), so a recording replays with its own geometry; --var overrides
# (--var down_height=0.55). Only when dataset.yaml does not exist (furrow check without data)
# are the simulator's tractor values used, with a note on stderr (docs/dataset.md "Geometry").
name: vo_klt_icr
description: KLT feature tracking + ICR heading, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_icr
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
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: undistort.out}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}", lateral: "${down_lateral}", tilt: "${down_tilt}", yaw: "${down_yaw}"}
    inputs: {flow: flow.flow}
  - id: motion
    type: vo.icr
    params: {heading: bisector}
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
