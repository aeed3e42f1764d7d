controller:
  ros__parameters:
    b0: 0.14803220821017626
    deadband_neg: 0.54
    deadband_pos: 0.54
    deadband_stop_neg: 0.5149499999999999
    deadband_stop_pos: 0.5073
    g: 0.1
    half_gain: true
    input_delay: 19
    k_eso: 5.0
    omega_cl: 2.0
    order: 1
