# Thesis Fig. 4.8: frame rate. The same 10 m straight run recorded at 30 and at 15 fps, estimated
# by FFT phase correlation and by KLT + ICR; the error along the 10 m path and at its end.
#   furrow ab experiments/frame_rate.yaml --out out/ab/frame_rate --jobs 2
name: frame_rate
description: "Fig. 4.8: 30 vs 15 fps, FFT phase correlation vs KLT + ICR, 10 m straight run"
reference: "thesis Fig. 4.8: error over the 10 m run at 30 and 15 fps (read our numbers off the table and plots below)"
variants:
  - name: fft
    graph: ../graphs/vo_phase_correlation.yaml
  - name: klt_icr
    graph: ../graphs/vo_klt_icr.yaml
  - name: klt_rigid
    graph: ../graphs/vo_klt_rigid.yaml
datasets:
  # Each repeat is a new simulated run (seed 11, 12, 13): the spread is run to run, as on a field.
  - name: fps30
    scenario: ../scenarios/straight_10m_30fps.yaml
    seed: 11
    seed_per_repeat: true
  - name: fps15
    scenario: ../scenarios/straight_10m_15fps.yaml
    seed: 11
    seed_per_repeat: true
repeats: 3
metrics: [final_error_m, final_percent, ate_unaligned_mean_m, ate_unaligned_max_m, rpe_percent]
compare: [fft, klt_icr]
# klt_rigid: the robust rigid fit instead of the ICR bisectors (docs/vo.md), same tracks.
eval:
  segments: [1, 2, 5]
