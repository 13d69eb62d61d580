# Visual odometry, FFT phase correlation (thesis 4.1, eq. 4.1-4.5) with rotation (issue 15):
# downward camera -> undistort (320x240, the thesis' optimum) -> the full-frame shift as prior,
# then the local shift of 3 x 3 tiles (px) -> ground projection (m, body frame) -> rigid fit of
# the tile vectors (rotation and translation, any camera position, sideways slip kept) -> dead
# reckoning -> ${out}/trajectory.tum. The thesis' arc model (heading from the lateral shift of
# a camera ahead of the axle) is graphs/vo_phase_correlation_arc.yaml.
# The vo_*.yaml graphs differ only in the method nodes between `camera` and `odom`:
#   diff graphs/vo_klt_icr.yaml graphs/vo_klt_rigid.yaml
# Undistortion, ground projection and the camera mounting (read from the dataset's dataset.yaml)
# are graphs/chains/camera.yaml's, included as `camera`: --var camera.height=0.55 overrides the
# mounting, --set camera.undistort.width=640 the frame size (docs/graph_yaml.md "Subgraphs").
name: vo_phase_correlation
description: FFT phase correlation of 3x3 tiles + rigid fit (rotation for any camera position), downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_phase_correlation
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
    type: vo.phase_correlation
    params: {subpixel: sinc, tiles_x: 3, tiles_y: 3, tile_size: 64}
    inputs: {image: camera.image}
  - id: motion
    type: vo.rigid_motion
    params: {min_tracks: 3}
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
