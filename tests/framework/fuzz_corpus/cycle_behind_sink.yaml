nodes:
  - id: rec
    type: t.record
    inputs: {a: mux.out}
  - id: counter
    type: util.counter
  - id: mux
    type: util.mux
    inputs:
      a: counter.out
      b: back.out
  - id: back
    type: util.pass
    inputs:
      in: mux.out
