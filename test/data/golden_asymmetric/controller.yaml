controller:
  ros__parameters:
    b0: 0.9504623188878155
    deadband_neg: 0.41076075335591694
    deadband_pos: 0.5284428892542128
    deadband_stop_neg: 0.41076075335591694
    deadband_stop_pos: 0.5284428892542128
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
