# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `illumination` off.
base: field_all.yaml
realism: {illumination: false}
