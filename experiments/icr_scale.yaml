# vo.icr with and without the scale compensation (docs/vo.md, "Scale compensation"): the thesis'
# plain bisector median against the one that first removes the flow's scale (camera height change
# between frames), on the 10 m straight run and the 10 m square loop, same tracks.
#   furrow ab experiments/icr_scale.yaml --out out/ab/icr_scale --jobs 2
name: icr_scale
description: "KLT + ICR: bisector median with vs without removing the flow's scale (vibration)"
reference: "thesis 4.2.2 (plain bisectors); Table 4.1 loop-closing 8.13 % on textured ground"
variants:
  - name: thesis
    graph: ../graphs/vo_klt_icr.yaml
    set: {motion.compensate_scale: false}
  - name: compensated
    graph: ../graphs/vo_klt_icr.yaml
  - name: rigid
    graph: ../graphs/vo_klt_rigid.yaml
datasets:
  - name: straight
    scenario: ../scenarios/straight_10m_30fps.yaml
    seed: 11
    seed_per_repeat: true
  - name: square
    scenario: ../scenarios/square_loop_textured.yaml
    seed: 21
    seed_per_repeat: true
repeats: 3
metrics: [final_percent, final_error_m, ate_unaligned_mean_m, rpe_percent]
compare: [compensated, thesis]
