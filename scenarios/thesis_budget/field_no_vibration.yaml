# Error budget (docs/simulator.md, "Error budget"): field_all.yaml without the clean simulator's
# own vibration (0.8-12 Hz body height, roll and pitch; RealismParams, docs/sim_render.md).
base: field_all.yaml
realism: {vibration: false}
