nodes:
  - ? : p
    type: t.params
