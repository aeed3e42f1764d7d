controller:
  ros__parameters:
    b0: 0.37931018014434026
    deadband_neg: 0.39675
    deadband_pos: 0.396
    deadband_stop_neg: 0.39675
    deadband_stop_pos: 0.396
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.96097079880163
    order: 2
