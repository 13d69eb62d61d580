# Phase-correlation visual odometry (thesis 4.1, 4.1.1, 4.3.2): one FFT shift per downward frame,
# heading from the lateral shift of the camera ahead of the axle (vo.arc_motion), dead reckoning.
# Included by graphs/vo_phase_correlation_arc.yaml and graphs/field_test_phase_correlation.yaml;
# same interface as chains/vo_klt_icr.yaml, so a graph swaps one for the other.
name: vo_phase_correlation_arc
inputs:
  image: downward camera frames (Image)
  start: {doc: "start pose (Pose2D); unconnected: the initial_pose parameter of odometry", optional: true}
outputs:
  pose: odometry.pose
  increment: odometry.increment
  displacement: motion.displacement
vars:
  dataset: out/datasets/small_default
nodes:
  - id: camera
    include: camera.yaml
    vars: {dataset: "${dataset}", camera: down}
    inputs: {image: inputs.image, flow: flow.flow}
  - id: flow
    type: vo.phase_correlation
    params: {subpixel: sinc}
    inputs: {image: camera.image}
  - id: motion
    type: vo.arc_motion
    params: {intention_filter: false}
    inputs: {flow: camera.flow}
  - id: odometry
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: inputs.start}
