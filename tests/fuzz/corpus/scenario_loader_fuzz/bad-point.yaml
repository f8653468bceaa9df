person:
  trajectory: {type: circle, center_m: [1, 2, 3]}
