# VO error budget (experiments/thesis_budget_vo.yaml): vo_all.yaml with the source `frame_timing` off.
base: vo_all.yaml
realism: {frame_timing: false}
