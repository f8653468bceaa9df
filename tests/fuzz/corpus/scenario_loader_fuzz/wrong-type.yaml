duration_s: 10
person:
  height_m: tall
