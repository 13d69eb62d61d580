# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `camera_calibration` off.
base: field_all.yaml
realism: {camera_calibration: false}
