# Thesis Fig. 7.6: the measurement validation gate. The field test with the chi-square gate on
# the normalized innovation squared (eq. 6.10) and without it ("without the measurement
# validation gate EKF failed to localize the tractor"), plus a sweep of the gate probability.
name: gating
description: "Fig. 7.6: EKF with and without the validation gate, and the gate probability"
reference: "thesis Fig. 7.6: without the gate the EKF fails to localize the tractor"
variants:
  - name: gate
    graph: ../graphs/field_test.yaml
  - name: no_gate
    graph: ../graphs/field_test_no_gate.yaml
  - name: "gate_p{ekf.gate_probability}"
    graph: ../graphs/field_test.yaml
    sweep:
      ekf.gate_probability: [0.9, 0.99]
datasets:
  - name: field
    scenario: ../scenarios/field_test.yaml
    seed: 71
    seed_per_repeat: true
repeats: 3
metrics: [ate_unaligned_mean_m, ate_unaligned_max_m, ate_unaligned_std_m, final_error_m]
compare: [gate, no_gate]
eval:
  align: none
