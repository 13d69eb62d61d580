# The thesis replication, loop tests (Table 4.1, 4.4.6; docs/simulator.md, "Error budget"): the
# thesis's own two-camera visual odometry and Furrow's defaults on the rover loops simulated under
# the thesis's conditions (every ground-camera source of the error budget on), on textured ground
# and on cut grass, the cut grass once more without the wind moving it. The field test is
# experiments/thesis_replication.yaml.
#
#   furrow ab experiments/thesis_loops.yaml --out out/ab/thesis_loops --jobs 2
#
# Variants: the thesis's method (graphs/thesis_method_vo_two_camera.yaml), ours with both cameras
# (graphs/vo_two_camera.yaml) and with the downward camera alone (graphs/vo_klt_icr.yaml).
# `final_percent` is the loop-closing error of Table 4.1 (final position error / distance).
name: thesis_loops
description: "Loop tests (4.4.6): the thesis's VO vs Furrow's under the thesis's conditions"
reference: >-
  thesis Table 4.1 loop closing: 8.13 % (32.6 m) and 5.93 % on textured ground, 35.39 % (35.5 m)
  on cut grass
variants:
  - name: thesis_vo_two_camera
    graph: ../graphs/thesis_method_vo_two_camera.yaml
  - name: ours_vo_two_camera
    graph: ../graphs/vo_two_camera.yaml
  - name: ours_vo_single
    graph: ../graphs/vo_klt_icr.yaml
datasets:
  - name: loop_textured
    scenario: ../scenarios/thesis_loop_textured.yaml
    seed: 41
    seed_per_repeat: true
  - name: loop_cut_grass
    scenario: ../scenarios/thesis_loop_cut_grass.yaml
    seed: 43
    seed_per_repeat: true
  - name: cut_grass_no_wind
    scenario: ../scenarios/thesis_budget/grass_no_grass_motion.yaml
    seed: 43
    seed_per_repeat: true
repeats: 2
metrics: [final_percent, final_error_m, ate_unaligned_mean_m, ate_unaligned_max_m]
compare: [thesis_vo_two_camera, ours_vo_two_camera]
eval:
  align: none
  tolerance_s: 0.1
timeout_s: 3600
