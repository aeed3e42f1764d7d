# Fast plant whose deadband differs by direction.
plant:
  K: 0.2
  tau: 0.1
  delay: 0.0
  d_pos: 0.45
  d_neg: 0.35
  gamma_min: -0.7
  gamma_max: 0.7
  noise_sigma: 0.002
  Ts: 0.01
