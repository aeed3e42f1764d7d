# Built-in simulated vehicle: the thesis's real vehicle as reconstructed in its Section 4.5
# (K = 0.145 rad/s, true lag 0.118 s, transport delay 0.17 s, deadband 298.5 of 550 mA = 0.54),
# with a start/stop deadband hysteresis like Figure 4.8 and the thesis's sensor noise.
# Valve units are normalised (current / V_max).
plant:
  K: 0.145
  tau: 0.118
  delay: 0.17
  d_pos: 0.54
  d_neg: 0.54
  d_stop_pos: 0.50
  d_stop_neg: 0.50
  gamma_min: -0.7
  gamma_max: 0.7
  noise_sigma: 0.002
  Ts: 0.01
