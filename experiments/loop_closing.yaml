# Thesis Table 4.1: loop closing. A 10 m x 10 m square loop on textured (tilled) ground and on
# cut grass, one downward camera vs two cameras fused by inverse variance (eq. 4.10). The
# loop-closing error is the final-position error as % of the distance driven (unaligned: the run
# starts at the ground-truth pose).
name: loop_closing
description: "Table 4.1: square loop, textured vs cut grass, single vs two-camera"
reference: "thesis Table 4.1: loop-closing error 8.13 % and 5.93 % of distance on textured ground (2.64 m over 32.6 m)"
variants:
  - name: single_camera
    graph: ../graphs/vo_klt_icr.yaml
  - name: two_camera
    graph: ../graphs/vo_two_camera.yaml
datasets:
  - name: textured
    scenario: ../scenarios/square_loop_textured.yaml
    seed: 21
    seed_per_repeat: true
  - name: cut_grass
    scenario: ../scenarios/square_loop_cut_grass.yaml
    seed: 21
    seed_per_repeat: true
repeats: 3
metrics: [final_percent, final_error_m, distance_m, ate_unaligned_mean_m, rpe_percent]
compare: [two_camera, single_camera]
