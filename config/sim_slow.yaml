# Slow delay-free plant (tau > 0.5 s): the thesis rule selects the order-2 ADRC.
plant:
  K: 0.3
  tau: 0.8
  delay: 0.0
  d_pos: 0.4
  d_neg: 0.4
  gamma_min: -0.7
  gamma_max: 0.7
  noise_sigma: 0.002
  Ts: 0.01
