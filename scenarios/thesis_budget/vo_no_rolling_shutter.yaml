# VO error budget (experiments/thesis_budget_vo.yaml): vo_all.yaml with the source `rolling_shutter` off.
base: vo_all.yaml
realism: {rolling_shutter: false}
