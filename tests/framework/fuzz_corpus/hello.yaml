# A first graph: a counter, an affine map and a CSV file. Runs without any dataset.
name: hello
description: Framework smoke test - counter -> scale -> CSV
vars:
  out: out/hello
nodes:
  - id: counter
    type: util.counter
    params: {count: 300, rate_hz: 30}
  - id: scale
    type: util.scale
    params: {gain: 0.5, offset: 1}
    inputs:
      in: counter.out
  - id: sink
    type: util.csv_sink
    params:
      path: ${out}/values.csv
    inputs:
      in: scale.out
