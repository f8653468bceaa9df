others:
  - height_m: 1.7
    trajectory: {type: line}
  - 3
