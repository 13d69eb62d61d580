# Thesis Fig. 4.11: error propagation. Error every 0.5 m over the 10 m straight run: the relative
# error per segment length (0.5 m to 10 m) and the error-vs-distance plot of each method
# (plots/<dataset>/<variant>/error_vs_distance.png next to the report).
name: error_propagation
description: "Fig. 4.11: error growth every 0.5 m over a 10 m straight run, per VO method"
reference: "thesis Fig. 4.11: error vs distance travelled, sampled every 0.5 m"
variants:
  - name: fft
    graph: ../graphs/vo_phase_correlation.yaml
  - name: klt_icr
    graph: ../graphs/vo_klt_icr.yaml
  - name: klt_rigid
    graph: ../graphs/vo_klt_rigid.yaml
datasets:
  - name: straight30
    scenario: ../scenarios/straight_10m_30fps.yaml
    seed: 11
    seed_per_repeat: true
repeats: 5
metrics: [final_error_m, final_percent, ate_unaligned_max_m, rpe_percent, rpe_deg_per_m]
compare: [klt_icr, fft]
eval:
  # Per-length numbers are in each cell's eval.json (relative.segments).
  segments: [0.5, 1, 2, 5, 10]
