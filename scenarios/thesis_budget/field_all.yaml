# Error budget (docs/simulator.md, "Error budget"; experiments/thesis_budget.yaml): the first 25 s
# of thesis_field_test.yaml (three passes and two headland turns, about 30 m), every source on.
# The field_no_*.yaml files are this run with one source off; the same seed gives every other
# source the same draws.
base: ../thesis_field_test.yaml
duration_s: 25
