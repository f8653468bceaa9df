base: &m {max_rate: 1.0, max_accel: 2.0}
robot:
  pan: *m
  tilt: *m
