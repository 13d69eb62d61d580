# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `ball_occlusion` off.
base: field_all.yaml
realism: {ball_occlusion: false}
