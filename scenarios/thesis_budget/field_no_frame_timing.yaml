# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `frame_timing` off.
base: field_all.yaml
realism: {frame_timing: false}
