# Visual odometry, feature tracking + ICR heading (thesis 4.2, 4.2.1, 4.2.2, 4.3.2):
# downward camera -> undistort (320x240, the thesis' optimum) -> KLT flow (px) -> ground
# projection (m, body frame) -> vehicle motion -> dead reckoning -> ${out}/trajectory.tum.
# The chain is graphs/chains/vo_klt_icr.yaml, included as `down` (graphs/field_test.yaml fuses the
# same chain with the stereo station): --set down.flow.max_features=300 tunes a node of it.
# Camera mounting: read from the dataset's dataset.yaml (`cameras.down`, written by `furrow sim`,
# `furrow import` and io.record), so a recording replays with its own geometry; --var overrides
# (--var down.camera.height=0.55). Only when dataset.yaml does not exist (furrow check without
# data) are the simulator's tractor values used, with a note on stderr (docs/dataset.md
# "Geometry"). The method variants graphs/vo_klt_rigid.yaml etc. include graphs/chains/camera.yaml
# and write their method nodes out.
name: vo_klt_icr
description: KLT feature tracking + ICR heading, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_icr
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down]}
  - id: down
    include: chains/vo_klt_icr.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: down.pose}
