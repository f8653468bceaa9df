sensor:
  model: perfect
