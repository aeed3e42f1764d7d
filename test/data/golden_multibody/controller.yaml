controller:
  ros__parameters:
    b0: 0.48547759575394506
    deadband_neg: 0.47272749999999997
    deadband_pos: 0.47456499999999996
    deadband_stop_neg: 0.47272749999999997
    deadband_stop_pos: 0.47456499999999996
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.5
    omega_cl: 7.965793368643143
    order: 1
