controller:
  ros__parameters:
    b0: 0.7034115694001126
    deadband_neg: 0.47481
    deadband_pos: 0.4733399999999999
    deadband_stop_neg: 0.47481
    deadband_stop_pos: 0.4733399999999999
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 5.0
    omega_cl: 6.240251469155714
    order: 1
