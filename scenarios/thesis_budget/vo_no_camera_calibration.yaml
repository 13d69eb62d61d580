# VO error budget (experiments/thesis_budget_vo.yaml): vo_all.yaml with the source `camera_calibration` off.
base: vo_all.yaml
realism: {camera_calibration: false}
