# Visual odometry, FFT phase correlation + heading from lateral shift, the thesis' method (4.1,
# 4.1.1, 4.3.2): downward camera -> undistort (320x240) -> one full-frame shift (px) -> ground
# projection (m, body frame) -> the non-holonomic arc model (heading from the lateral shift of a
# camera ahead of the axle) -> dead reckoning -> ${out}/trajectory.tum. Only for a vehicle that
# cannot slide sideways with its camera well ahead of the axle (the tractor); vo_phase_correlation
# measures rotation from tiles for any camera position (docs/vo.md).
# The chain is graphs/chains/vo_phase_correlation_arc.yaml, included as `down`, the same one that
# graphs/field_test_phase_correlation.yaml fuses with the stereo station.
# Camera mounting: read from the dataset's dataset.yaml (`cameras.down`), so a recording replays
# with its own geometry; --var overrides (--var down.camera.height=0.55). Only when dataset.yaml
# does not exist (furrow check without data) are the simulator's tractor values used, with a note
# on stderr (docs/dataset.md "Geometry").
name: vo_phase_correlation_arc
description: FFT phase correlation + arc-model heading, downward camera
vars:
  dataset: out/datasets/small_default
  out: out/vo_phase_correlation_arc
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down]}
  - id: down
    include: chains/vo_phase_correlation_arc.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, start: data.groundtruth}
  - id: trajectory
    type: io.tum_sink
    params: {path: "${out}/trajectory.tum"}
    inputs: {pose: down.pose}
