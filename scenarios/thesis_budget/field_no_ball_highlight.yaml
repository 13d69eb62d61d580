# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `ball_highlight` off.
base: field_all.yaml
realism: {ball_highlight: false}
