controller:
  estimation: {height: true, drift_feedforward: true, height_prior_m: 1.6}
