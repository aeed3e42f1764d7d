controller:
  ros__parameters:
    b0: 0.5008592868978775
    deadband_neg: 0.4341375
    deadband_pos: 0.435825
    deadband_stop_neg: 0.4341375
    deadband_stop_pos: 0.435825
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.5
    omega_cl: 9.0
    order: 1
