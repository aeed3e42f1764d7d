controller:
  ros__parameters:
    b0: 0.9511086845473915
    deadband_neg: 0.4113674999999999
    deadband_pos: 0.5271637499999999
    deadband_stop_neg: 0.4113674999999999
    deadband_stop_pos: 0.5271637499999999
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
