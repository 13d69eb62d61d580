# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `rolling_shutter` off.
base: field_all.yaml
realism: {rolling_shutter: false}
