controller:
  lost_target: {sweep_rate_radps: -1, image_margin_px: 5}
  servo: {pan_deadband_rad: 0.1}
