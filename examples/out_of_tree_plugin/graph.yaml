# Uses the out-of-tree node together with the installed util nodes.
vars:
  out: out/example
nodes:
  - id: counter
    type: util.counter
    params: {count: 100}
  - id: threshold
    type: example.threshold
    params: {threshold: 60}
    inputs: {in: counter.out}
  - id: sink
    type: util.csv_sink
    params: {path: "${out}/above.csv"}
    inputs: {in: threshold.out}
