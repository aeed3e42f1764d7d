controller:
  ros__parameters:
    b0: 0.9511801187500452
    deadband_neg: 0.4198909474161722
    deadband_pos: 0.5411275211464442
    deadband_stop_neg: 0.4198909474161722
    deadband_stop_pos: 0.5411275211464442
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.0
    omega_cl: 10.168478675187778
    order: 1
