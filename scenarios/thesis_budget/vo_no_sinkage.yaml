# VO error budget (experiments/thesis_budget_vo.yaml): vo_all.yaml with the source `sinkage` off.
base: vo_all.yaml
realism: {sinkage: false}
