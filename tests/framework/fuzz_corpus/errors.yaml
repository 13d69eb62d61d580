nodes:
  - id: counter
    type: util.countr
    params: {count: -1, colour: red}
  - id: counter
    type: util.pass
    inputs: {in: nowhere.out, x: counter.nope}
  - id: pose
    type: t.pose
    inputs: {pose: counter.out}
  - id: a
    type: util.pass
    inputs: {in: b.out}
  - id: b
    type: util.pass
    inputs: {in: a.out}
