controller:
  ros__parameters:
    b0: 0.29025229221908583
    deadband_neg: 0.593835
    deadband_pos: 0.593835
    deadband_stop_neg: 0.5491063465385336
    deadband_stop_pos: 0.5525708084771628
    g: 0.1
    half_gain: true
    input_delay: 16
    k_eso: 2.5
    omega_cl: 7.050429332435452
    order: 1
