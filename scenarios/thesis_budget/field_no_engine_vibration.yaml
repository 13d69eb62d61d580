# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `engine_vibration` off.
base: field_all.yaml
realism: {engine_vibration: false}
