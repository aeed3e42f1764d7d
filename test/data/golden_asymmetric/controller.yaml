controller:
  ros__parameters:
    b0: 0.20001404352459118
    deadband_neg: 0.35009999999999997
    deadband_pos: 0.44865
    deadband_stop_neg: 0.35009999999999997
    deadband_stop_pos: 0.44865
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 5.0
    omega_cl: 2.0
    order: 1
