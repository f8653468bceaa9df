name: x
camera:
  fx_px: 300
  fxx_px: 3
