# Fast delay-free plant like the thesis's simulation vehicle V0 (Table 3.3): order-1 regime.
plant:
  K: 0.1478
  tau: 0.0734
  delay: 0.0
  d_pos: 0.3868
  d_neg: 0.3868
  gamma_min: -0.7
  gamma_max: 0.7
  noise_sigma: 0.002
  Ts: 0.01
