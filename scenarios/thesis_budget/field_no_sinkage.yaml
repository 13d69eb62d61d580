# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `sinkage` off.
base: field_all.yaml
realism: {sinkage: false}
