# Error budget (docs/simulator.md): thesis_loop_cut_grass.yaml with the source `grass_motion` off.
base: ../thesis_loop_cut_grass.yaml
realism: {grass_motion: false}
