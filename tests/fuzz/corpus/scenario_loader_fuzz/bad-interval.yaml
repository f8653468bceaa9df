sensor:
  occlusions_s: [[3, 1], [1, 2]]
