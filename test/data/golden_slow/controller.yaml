controller:
  ros__parameters:
    b0: 0.31854498679717963
    deadband_neg: 0.4878520935870845
    deadband_pos: 0.48783559682789335
    deadband_stop_neg: 0.4878520935870845
    deadband_stop_pos: 0.48783559682789335
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1124046274021915
    order: 2
