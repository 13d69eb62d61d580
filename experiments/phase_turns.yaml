# Issue 15 item 7: does phase correlation still under-read turns? The 10 m square loop of Table 4.1
# (four left pivot turns, 360 deg in all, downward camera at the tractor's mounting 0.75 m ahead
# of the axle), estimated by the default phase-correlation graph (3x3 tiles -> ground projection
# -> rigid fit) and by the thesis' arc model (full-frame shift, heading from the lateral shift).
# An under-read of the turns shows as a negative turn_error_percent in every repeat (the total
# turn read against the true one, furrow eval "Total turn"; docs/vo.md "Phase correlation").
#   furrow ab experiments/phase_turns.yaml --out out/ab/phase_turns --jobs 2
name: phase_turns
description: "Square loop: tiled phase correlation vs the arc model, turn under-read"
reference: "issue 15: the arc model under-read every turn by about 1 % of the rotation on an independent renderer"
variants:
  - name: tiles
    graph: ../graphs/vo_phase_correlation.yaml
  - name: arc
    graph: ../graphs/vo_phase_correlation_arc.yaml
datasets:
  - name: textured
    scenario: ../scenarios/square_loop_textured.yaml
    seed: 21
    seed_per_repeat: true
repeats: 2
metrics: [final_percent, final_error_m, turn_error_percent, turn_abs_error_deg, heading_unaligned_rmse_deg, ate_unaligned_mean_m, distance_m]
compare: [tiles, arc]
