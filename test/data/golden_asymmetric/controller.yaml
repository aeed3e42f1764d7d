controller:
  ros__parameters:
    b0: 0.9508821057721234
    deadband_neg: 0.4111431915897351
    deadband_pos: 0.5293312910750645
    deadband_stop_neg: 0.4111431915897351
    deadband_stop_pos: 0.5293312910750645
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
