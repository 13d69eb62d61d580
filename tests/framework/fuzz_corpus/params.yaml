#!
nodes:
  - id: counter
    type: util.counter
  - id: p
    type: t.params
    params:
      gain: -2.5e0
      window: 0x10
      enabled: True
      mode: slow
      offsets: [1, 2]
      name: "quoted ${out}"
    inputs: {in: counter.out}
  - id: f
    type: t.fail
    params: {at: 3, mode: error}
    inputs: {in: p.out}
  - id: s
    type: util.csv_sink
    params: {path: "${out}/f.csv", header: false}
    inputs: {in: f.out}
