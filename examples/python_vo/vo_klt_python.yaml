# graphs/vo_klt_icr.yaml with its motion node swapped for a Python prototype (rigid_vo.py, beside
# this file): the only edit is the `motion` node below (diff it with graphs/vo_klt_icr.yaml).
#   build/bin/furrow run examples/python_vo/vo_klt_python.yaml --var dataset=D --var out=O --stats
#   python3 examples/python_vo/ab_compare.py D          # A/B against the C++ graph, with a plot
name: vo_klt_python
description: KLT feature tracking + a rigid fit in Python (examples/python_vo/rigid_vo.py)
vars:
  dataset: out/datasets/small_default
  out: out/vo_klt_python
nodes:
  - id: data
    type: capture.dataset
    params: {path: "${dataset}", require: [down]}
  - id: camera
    include: ../../graphs/chains/camera.yaml
    vars: {dataset: "${dataset}"}
    inputs: {image: data.down, flow: flow.flow}
  # --- method ---
  - id: flow
    type: vo.klt
    params: {max_features: 200}
    inputs: {image: camera.image}
  - id: motion
    type: python.node          # was: vo.icr, params {heading: bisector}
    params: {module: rigid_vo.py, class: RigidVo, trim: 0.25}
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
