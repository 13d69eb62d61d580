# The downward visual odometry of the evaluated system, written once (thesis 4.2, 4.2.1, 4.2.2,
# 4.3.2): camera frames -> undistort -> KLT flow (px) -> ground projection (m, body frame) -> ICR
# vehicle motion -> dead reckoning. graphs/vo_klt_icr.yaml runs it alone, graphs/field_test.yaml
# fuses it with the stereo station; the A/B variants swap the method nodes.
#
#   - id: down
#     include: chains/vo_klt_icr.yaml
#     vars: {dataset: "${dataset}"}
#     inputs: {image: data.down, start: data.groundtruth}
#
# Then --set down.flow.max_features=300 tunes the tracker, --var down.camera.height=0.55
# overrides the mounting read from the dataset (chains/camera.yaml).
name: vo_klt_icr
inputs:
  image: downward camera frames (Image)
  start: {doc: "start pose, e.g. the dataset's first groundtruth pose (Pose2D); unconnected: the initial_pose parameter of odometry", optional: true}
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
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: camera.image}
  - id: motion
    type: vo.icr
    params: {heading: bisector}
    inputs: {flow: camera.flow}
  - id: odometry
    type: vo.odometry
    params: {model: se2}
    inputs: {displacement: motion.displacement, start: inputs.start}
