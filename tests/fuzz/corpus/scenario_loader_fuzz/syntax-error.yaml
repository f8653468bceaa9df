name: x
camera: {fx_px: 3
