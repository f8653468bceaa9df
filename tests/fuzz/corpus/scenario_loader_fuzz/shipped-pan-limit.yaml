# Stress case: the person circles the robot at 0.5 rad/s (0.85 m/s) while the pan joint is
# limited to +-1.5 rad. Rule c4 turns the base at only 0.1 * alpha, so the pan runs into its limit
# and the person leaves the view unless the controller turns the base in time.
name: pan-limit
description: person circling the robot faster than rule c4 turns the base; pan limit +-1.5 rad
duration_s: 40
camera: {width_px: 640, height_px: 480, fx_px: 200}
target: {H_px: 100}
robot:
  initial: {theta_rad: 3.1416, tilt_rad: 0.1171}
  pan: {min_rad: -1.5, max_rad: 1.5}
person:
  height_m: 1.8
  trajectory: {type: circle, center_m: [0.0, 0.0], radius_m: 1.7, rate_radps: 0.5}
