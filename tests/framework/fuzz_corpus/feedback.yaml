name: feedback
vars: {n: 5}
nodes:
  - id: counter
    type: util.counter
    params: {count: "${n}", rate_hz: 30}
  - id: mux
    type: util.mux
    input_policy: latest
    inputs:
      a: counter.out
      b: {from: back.out, feedback: true}
  - id: back
    type: util.pass
    inputs:
      in: {from: mux.out, queue: latest, capacity: 2}
  - id: sink
    type: t.record
    params: {key: k}
    inputs: {a: mux.out, b: back.out}
