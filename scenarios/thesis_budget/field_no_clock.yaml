# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `clock` off.
base: field_all.yaml
realism: {clock: false}
