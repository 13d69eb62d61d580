# The error budget of the downward camera alone (docs/simulator.md, "Error budget"): the first
# 25 s of the thesis-conditions field test without the station (the station is what makes a
# dataset slow to simulate), every ground-camera source on (`all`) and each switched off in turn.
# The thesis's VO is graphs/vo_klt_icr.yaml set as in graphs/thesis_method_field_test.yaml (plain
# LK, thesis ICR heading without scale compensation, sample variance, eq. 4.6).
#
#   furrow ab experiments/thesis_budget_vo.yaml --out out/ab/thesis_budget_vo --jobs 2
name: thesis_budget_vo
description: "VO error budget: each ground-camera source of the thesis's hardware off in turn (field test, 25 s)"
reference: "thesis Table 4.1: loop closing 8.13 % / 5.93 % of distance on textured ground"
variants:
  - name: thesis_vo
    graph: ../graphs/vo_klt_icr.yaml
    set: {flow.motion_prior: "false", flow.predict_motion: "false", flow.edge_mask: "false",
          motion.heading: thesis, motion.compensate_scale: "false", motion.variance: sample,
          odom.model: thesis}
  - name: ours_vo
    graph: ../graphs/vo_klt_icr.yaml
datasets:
  - {name: all, scenario: ../scenarios/thesis_budget/vo_all.yaml, seed: 71}
  - {name: no_terrain, scenario: ../scenarios/thesis_budget/vo_no_terrain.yaml, seed: 71}
  - {name: no_rolling_shutter, scenario: ../scenarios/thesis_budget/vo_no_rolling_shutter.yaml, seed: 71}
  - {name: no_camera_calibration, scenario: ../scenarios/thesis_budget/vo_no_camera_calibration.yaml, seed: 71}
  - {name: no_frame_timing, scenario: ../scenarios/thesis_budget/vo_no_frame_timing.yaml, seed: 71}
  - {name: no_engine_vibration, scenario: ../scenarios/thesis_budget/vo_no_engine_vibration.yaml, seed: 71}
  - {name: no_sinkage, scenario: ../scenarios/thesis_budget/vo_no_sinkage.yaml, seed: 71}
repeats: 1
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, final_error_m, final_percent]
compare: [thesis_vo, ours_vo]
eval:
  align: none
  tolerance_s: 0.1
timeout_s: 3600
