# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `servo` off.
base: field_all.yaml
realism: {servo: false}
