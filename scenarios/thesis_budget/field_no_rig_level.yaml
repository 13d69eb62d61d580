# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `rig_level` off.
base: field_all.yaml
realism: {rig_level: false}
