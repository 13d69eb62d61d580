# The thesis estimated its EKF's process-noise coefficients "experimentally" (6.0.3, eq. 6.8).
# This run is that experiment for the thesis's method under the thesis's conditions: the field
# test's tilling pattern with its downward camera and every ground source of the error budget, on
# its own seed (not one of the evaluated datasets), no station. docs/simulator.md ("Error budget")
# has the commands; the result is in graphs/thesis_method_field_test.yaml (ekf.k_*).
name: thesis_noise_calibration
base: thesis_field_test.yaml
seed: 1001
sensors:
  station: {enabled: false}
