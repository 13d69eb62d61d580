# Thesis Fig. 5.6: stereo station range accuracy. The station alone (tag detection, scan-line
# match, disparity -> range and bearing, eq. 5.12-5.13) localizing the vehicle over the field
# test run, out to 15 m. The error along the path (error_path.png) shows how it grows with range.
name: stereo_range
description: "Fig. 5.6: stereo station position error (range up to 15 m), station alone"
reference: "thesis Fig. 5.6: stereo range error vs distance from the station"
variants:
  - name: station
    graph: ../graphs/station.yaml
  # The same estimate taken from the full field-test graph (its stereo-only output).
  - name: field_graph_stereo
    graph: ../graphs/field_test.yaml
    trajectory: stereo_trajectory.tum
datasets:
  - name: field
    scenario: ../scenarios/field_test.yaml
    seed: 71
    seed_per_repeat: true
repeats: 3
metrics: [ate_unaligned_mean_m, ate_unaligned_std_m, ate_unaligned_max_m, p70_unaligned_m, matched]
compare: [station, field_graph_stereo]
eval:
  align: none          # the station is the world origin: no alignment
  tolerance_s: 0.1     # 5 Hz fixes against 30 Hz ground truth
