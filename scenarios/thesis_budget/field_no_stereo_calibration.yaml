# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `stereo_calibration` off.
base: field_all.yaml
realism: {stereo_calibration: false}
