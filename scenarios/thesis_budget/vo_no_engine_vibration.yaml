# VO error budget (experiments/thesis_budget_vo.yaml): vo_all.yaml with the source `engine_vibration` off.
base: vo_all.yaml
realism: {engine_vibration: false}
