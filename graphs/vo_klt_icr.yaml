# Visual odometry, feature tracking + ICR heading (thesis 4.2, 4.2.1, 4.2.2, 4.3.2):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> ground
# projection (m, body frame) -> vehicle motion -> dead reckoning -> ${out}/trajectory.tum.
# The four vo_*.yaml graphs differ only in the method nodes between `undistort` and `odom`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_rigid.yaml
# Camera mounting (defaults: the simulator's tractor preset, dataset.yaml `cameras.down`):
#   --var down_height=0.60 --var down_ahead=0.75
name: vo_klt_icr
description: KLT feature tracking + ICR heading, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_icr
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
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${dataset}/calib/down.yaml", height: "${down_height}", ahead: "${down_ahead}"}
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
