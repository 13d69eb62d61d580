# Thesis Fig. 4.9-4.10: frame size. The straight 10 m run rendered at 640x480, 320x240 and
# 160x120 (same field of view); every method processes the frames at their native size (the
# dataset's `set` overrides the graphs' default 320x240 undistort output). Accuracy and the
# per-node timing table answer "how small can the frame be".
name: frame_size
description: "Fig. 4.9-4.10: frame size 640x480 / 320x240 / 160x120 vs accuracy and processing time"
reference: "thesis Fig. 4.9-4.10 (error and processing time per frame size); the thesis settles on 320x240"
variants:
  - name: fft
    graph: ../graphs/vo_phase_correlation.yaml
  - name: klt_icr
    graph: ../graphs/vo_klt_icr.yaml
  - name: klt_rigid
    graph: ../graphs/vo_klt_rigid.yaml
datasets:
  - name: px640
    scenario: ../scenarios/frame_size_640.yaml
    seed: 12
    seed_per_repeat: true
    set: {camera.undistort.width: 640, camera.undistort.height: 480}
  - name: px320
    scenario: ../scenarios/frame_size_320.yaml
    seed: 12
    seed_per_repeat: true
    set: {camera.undistort.width: 320, camera.undistort.height: 240}
  - name: px160
    scenario: ../scenarios/frame_size_160.yaml
    seed: 12
    seed_per_repeat: true
    set: {camera.undistort.width: 160, camera.undistort.height: 120}
repeats: 3
metrics: [final_error_m, ate_unaligned_mean_m, rpe_percent, heading_unaligned_rmse_deg]
compare: [fft, klt_icr]
eval:
  segments: [1, 2, 5]
