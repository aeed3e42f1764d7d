controller:
  ros__parameters:
    b0: 0.5910684822417853
    deadband_neg: 0.45543
    deadband_pos: 0.45401999999999987
    deadband_stop_neg: 0.45543
    deadband_stop_pos: 0.45401999999999987
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 4.0
    omega_cl: 7.050429332435452
    order: 1
