# Thesis Table 7.1: the field test. The fused estimate (gated EKF: VO + stereo fixes) against VO
# alone and the stereo station alone, all three from one graph (it writes trajectory.tum,
# vo_trajectory.tum and stereo_trajectory.tum; each variant evaluates one of them). The station
# sits at the field corner, the world origin, so errors are unaligned as in the thesis.
name: field_test
description: "Table 7.1: EKF vs VO alone vs stereo alone, tilling pattern in a 10 m x 10 m field"
reference: "thesis Table 7.1 (EKF): mean error 53.84 cm, max 152.40 cm, std 35.59 cm"
variants:
  - name: ekf
    graph: ../graphs/field_test.yaml
  - name: vo_alone
    graph: ../graphs/field_test.yaml
    trajectory: vo_trajectory.tum
  - name: stereo_alone
    graph: ../graphs/field_test.yaml
    trajectory: stereo_trajectory.tum
  - name: ekf_phase_correlation
    graph: ../graphs/field_test_phase_correlation.yaml
datasets:
  - name: field
    scenario: ../scenarios/field_test.yaml
    seed: 71
    seed_per_repeat: true
repeats: 3
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, ate_unaligned_std_m, p70_unaligned_m, final_error_m]
compare: [ekf, vo_alone]
eval:
  align: none
  tolerance_s: 0.1
