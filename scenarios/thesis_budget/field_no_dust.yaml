# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `dust` off.
base: field_all.yaml
realism: {dust: false}
