controller:
  ros__parameters:
    b0: 0.14787406678913603
    deadband_neg: 0.38760000000000006
    deadband_pos: 0.38639999999999997
    deadband_stop_neg: 0.38760000000000006
    deadband_stop_pos: 0.38639999999999997
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 5.0
    omega_cl: 2.0
    order: 1
