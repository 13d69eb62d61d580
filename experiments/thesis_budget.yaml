# The error budget (docs/simulator.md, "Error budget"): the final and mean error of the thesis's
# method and of Furrow's defaults with each source of the thesis's hardware switched off in turn,
# on the first 25 s of the thesis-conditions field test (one seed; every dataset has the same
# draws for the sources that stay on). `field_all` has every source on, `field_none` none.
#
#   furrow ab experiments/thesis_budget.yaml --out out/ab/thesis_budget --jobs 2
#
# Sources that touch only one sensor show in its own variant (`*_station`: the stereo station
# alone; `*_vo`: the downward camera alone) and, through the filter, in `*_ekf`.
name: thesis_budget
description: "Error budget: each source of the thesis's hardware switched off in turn (field test, 25 s)"
reference: "thesis Table 7.1 (EKF, whole field test): mean 53.84 cm, max 152.40 cm"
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
  - {name: all, scenario: ../scenarios/thesis_budget/field_all.yaml, seed: 71}
  - {name: none, scenario: ../scenarios/thesis_budget/field_none.yaml, seed: 71}
  - {name: no_stereo_calibration, scenario: ../scenarios/thesis_budget/field_no_stereo_calibration.yaml, seed: 71}
  - {name: no_stereo_sync, scenario: ../scenarios/thesis_budget/field_no_stereo_sync.yaml, seed: 71}
  - {name: no_rolling_shutter, scenario: ../scenarios/thesis_budget/field_no_rolling_shutter.yaml, seed: 71}
  - {name: no_auto_exposure, scenario: ../scenarios/thesis_budget/field_no_auto_exposure.yaml, seed: 71}
  - {name: no_ball_occlusion, scenario: ../scenarios/thesis_budget/field_no_ball_occlusion.yaml, seed: 71}
  - {name: no_ball_highlight, scenario: ../scenarios/thesis_budget/field_no_ball_highlight.yaml, seed: 71}
  - {name: no_servo, scenario: ../scenarios/thesis_budget/field_no_servo.yaml, seed: 71}
  - {name: no_rig_level, scenario: ../scenarios/thesis_budget/field_no_rig_level.yaml, seed: 71}
  - {name: no_clock, scenario: ../scenarios/thesis_budget/field_no_clock.yaml, seed: 71}
  - {name: no_terrain, scenario: ../scenarios/thesis_budget/field_no_terrain.yaml, seed: 71}
  - {name: no_sinkage, scenario: ../scenarios/thesis_budget/field_no_sinkage.yaml, seed: 71}
  - {name: no_engine_vibration, scenario: ../scenarios/thesis_budget/field_no_engine_vibration.yaml, seed: 71}
  - {name: no_vibration, scenario: ../scenarios/thesis_budget/field_no_vibration.yaml, seed: 71}
  - {name: no_dust, scenario: ../scenarios/thesis_budget/field_no_dust.yaml, seed: 71}
  - {name: no_illumination, scenario: ../scenarios/thesis_budget/field_no_illumination.yaml, seed: 71}
  - {name: no_frame_timing, scenario: ../scenarios/thesis_budget/field_no_frame_timing.yaml, seed: 71}
  - {name: no_camera_calibration, scenario: ../scenarios/thesis_budget/field_no_camera_calibration.yaml, seed: 71}
repeats: 1
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, final_error_m, final_percent]
compare: [thesis_ekf, ours_ekf]
eval:
  align: none
  tolerance_s: 0.1
timeout_s: 3600
