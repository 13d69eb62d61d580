# The thesis replication (docs/simulator.md, "Error budget"; docs/experiments.md): the thesis's own
# method and Furrow's default graphs on datasets simulated under the thesis's conditions (every
# source of the error budget on at the thesis's hardware), beside the thesis's tables.
#
#   furrow ab experiments/thesis_replication.yaml --out out/ab/thesis_replication --jobs 2
#
# Datasets: the field test of 7.1 (Table 7.1, station 5.6) and the rover loops of 4.4.6 (Table
# 4.1) on textured ground and on cut grass, the cut grass once more without the wind moving it.
# Variants: the thesis's method (graphs/thesis_method_*.yaml) and ours (graphs/thesis_rig_field_test
# = graphs/field_test.yaml with the raw station pair rectified; graphs/vo_two_camera.yaml,
# graphs/vo_klt_icr.yaml). `furrow ab` runs every variant on every dataset: the field-test
# variants need the station and fail at once on the loop datasets, the two-camera variants need
# the forward camera and fail at once on the field test (reported as failed, "required stream").
name: thesis_replication
description: "The thesis's method vs Furrow's defaults under the thesis's conditions (error budget on)"
reference: >-
  thesis Table 7.1 (EKF): mean 53.84 cm, max 152.40 cm, std 35.59 cm, 70 % below 70 cm (Fig. 7.8);
  station alone about +-1 m at 10-15 m with sudden jumps (5.6); Table 4.1 loop closing 8.13 % and
  5.93 % on textured ground, 35.39 % on cut grass
variants:
  - name: thesis_ekf
    graph: ../graphs/thesis_method_field_test.yaml
  - name: thesis_vo
    graph: ../graphs/thesis_method_field_test.yaml
    trajectory: vo_trajectory.tum
  - name: thesis_station
    graph: ../graphs/thesis_method_field_test.yaml
    trajectory: stereo_trajectory.tum
  - name: ours_ekf
    graph: ../graphs/thesis_rig_field_test.yaml
  - name: ours_vo
    graph: ../graphs/thesis_rig_field_test.yaml
    trajectory: vo_trajectory.tum
  - name: ours_station
    graph: ../graphs/thesis_rig_field_test.yaml
    trajectory: stereo_trajectory.tum
  - name: thesis_vo_two_camera
    graph: ../graphs/thesis_method_vo_two_camera.yaml
  - name: ours_vo_two_camera
    graph: ../graphs/vo_two_camera.yaml
  - name: ours_vo_single
    graph: ../graphs/vo_klt_icr.yaml
datasets:
  - name: field
    scenario: ../scenarios/thesis_field_test.yaml
    seed: 71
    seed_per_repeat: true
  - name: loop_textured
    scenario: ../scenarios/thesis_loop_textured.yaml
    seed: 41
    seed_per_repeat: true
    var: {down_height: "0.50", down_ahead: "-0.15"}
  - name: loop_cut_grass
    scenario: ../scenarios/thesis_loop_cut_grass.yaml
    seed: 43
    seed_per_repeat: true
    var: {down_height: "0.50", down_ahead: "-0.15"}
  - name: cut_grass_no_wind
    scenario: ../scenarios/thesis_budget/grass_no_grass_motion.yaml
    seed: 43
    seed_per_repeat: true
    var: {down_height: "0.50", down_ahead: "-0.15"}
repeats: 2
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, ate_unaligned_std_m, p70_unaligned_m,
          final_percent, final_error_m]
compare: [thesis_ekf, ours_ekf]
eval:
  align: none
  tolerance_s: 0.1
timeout_s: 3600
