controller:
  ros__parameters:
    b0: 0.9524093898882134
    deadband_neg: 0.41429999999999984
    deadband_pos: 0.54498
    deadband_stop_neg: 0.41429999999999984
    deadband_stop_pos: 0.54498
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 2.0
    omega_cl: 10.168478675187778
    order: 1
