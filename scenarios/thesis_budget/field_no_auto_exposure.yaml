# Error budget (docs/simulator.md, "Error budget"): field_all.yaml with the source `auto_exposure` off.
base: field_all.yaml
realism: {auto_exposure: false}
