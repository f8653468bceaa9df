mpc:
  horizon: 5
  fov_margin_u_px: 30
  solver: ceres
  weights: {q_e_u_per_px2: 0.1}
