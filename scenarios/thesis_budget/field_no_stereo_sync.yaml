# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `stereo_sync` off.
base: field_all.yaml
realism: {stereo_sync: false}
