# The thesis replication, field test (docs/simulator.md, "Error budget"; docs/experiments.md): the
# thesis's own method and Furrow's default graph on the field test of 7.1 simulated under the
# thesis's conditions (every source of the error budget on at the thesis's hardware), beside
# Table 7.1 and the station's +-1 m of 5.6. The loop tests of Table 4.1 are
# experiments/thesis_loops.yaml.
#
#   furrow ab experiments/thesis_replication.yaml --out out/ab/thesis_replication --jobs 2
#
# Variants: the thesis's method (graphs/thesis_method_field_test.yaml) and ours
# (graphs/thesis_rig_field_test = graphs/field_test.yaml with the raw station pair rectified), each
# scored three times: EKF, VO alone, station alone.
name: thesis_replication
description: "Field test (7.1): the thesis's method vs Furrow's defaults under the thesis's conditions"
reference: >-
  thesis Table 7.1 (EKF): mean 53.84 cm, max 152.40 cm, std 35.59 cm, 70 % below 70 cm (Fig. 7.8);
  station alone about +-1 m at 10-15 m with sudden jumps (5.6)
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
datasets:
  - name: field
    scenario: ../scenarios/thesis_field_test.yaml
    seed: 71
    seed_per_repeat: true
repeats: 2
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, ate_unaligned_std_m, p70_unaligned_m,
          final_percent, final_error_m]
compare: [thesis_ekf, ours_ekf]
eval:
  align: none
  tolerance_s: 0.1
timeout_s: 3600
