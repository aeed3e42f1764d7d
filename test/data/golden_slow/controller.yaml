controller:
  ros__parameters:
    b0: 0.316309206198714
    deadband_neg: 0.4901556625955691
    deadband_pos: 0.489398711446518
    deadband_stop_neg: 0.4901556625955691
    deadband_stop_pos: 0.489398711446518
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1054775448719183
    order: 2
