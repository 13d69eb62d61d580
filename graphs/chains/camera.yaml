# One camera looking at the ground, written once: undistortion of its frames and ground projection
# of the pixel flow that a tracker between the two measures on them (thesis 4.3.2, 4.4.3).
# Calibration and mounting come from the dataset: calib/${camera}.yaml and dataset.yaml's
# `cameras.${camera}` (written by `furrow sim`, `furrow import` and io.record), so a recording
# replays with its own geometry. The including graph or the command line overrides them
# (`vars: {height: "0.55"}`, `--var down.camera.height=0.55`); an override that contradicts
# dataset.yaml is reported as a note. Only when dataset.yaml does not exist (furrow check without
# data) are the default_* values used, with a note (docs/dataset.md "Geometry").
#
#   - id: camera
#     include: chains/camera.yaml
#     vars: {dataset: "${dataset}"}
#     inputs: {image: data.down, flow: flow.flow}   # then flow's input is camera.image
name: camera
inputs:
  image: the camera's frames (Image)
  flow: pixel flow measured on outputs.image (FlowField)
outputs:
  image: undistort.out
  flow: project.flow
vars:
  dataset: out/datasets/small_default
  camera: down
  calibration: "${dataset}/calib/${camera}.yaml"
  # Live mode: `latest` lets a slow chain drop frames (counted) instead of queueing stale ones.
  queue: fifo
  # 320x240, the thesis' optimum (4.2.1).
  width: "320"
  height_px: "240"
  # The simulator's tractor preset, for a dataset without dataset.yaml only.
  default_height: "0.60"
  default_ahead: "0.75"
  default_lateral: "0"
  default_tilt: "1.5707963267948966"
  default_yaw: "0"
  height: {from: "${dataset}/dataset.yaml", key: "cameras.${camera}.position_body.2", default: "${default_height}"}
  ahead: {from: "${dataset}/dataset.yaml", key: "cameras.${camera}.position_body.0", default: "${default_ahead}"}
  lateral: {from: "${dataset}/dataset.yaml", key: "cameras.${camera}.position_body.1", default: "${default_lateral}"}
  tilt: {from: "${dataset}/dataset.yaml", key: "cameras.${camera}.pitch_down_rad", default: "${default_tilt}"}
  yaw: {from: "${dataset}/dataset.yaml", key: "cameras.${camera}.yaw_rad", default: "${default_yaw}"}
nodes:
  - id: undistort
    type: undistort
    params: {calibration: "${calibration}", width: "${width}", height: "${height_px}"}
    inputs: {in: {from: inputs.image, queue: "${queue}"}}
  - id: project
    type: vo.ground_projection
    params: {model: pinhole, calibration: "${calibration}", height: "${height}", ahead: "${ahead}", lateral: "${lateral}", tilt: "${tilt}", yaw: "${yaw}"}
    inputs: {flow: inputs.flow}
