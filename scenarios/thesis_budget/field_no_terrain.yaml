# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `terrain` off.
base: field_all.yaml
realism: {terrain: false}
