# VO error budget (experiments/thesis_budget_vo.yaml): field_all.yaml without the station (the
# downward camera alone is scored; the station is what makes a dataset slow to simulate).
base: field_all.yaml
sensors:
  station: {enabled: false}
