controller:
  ros__parameters:
    b0: 0.7039085094785611
    deadband_neg: 0.47453140309691905
    deadband_pos: 0.47426609250775614
    deadband_stop_neg: 0.47453140309691905
    deadband_stop_pos: 0.47426609250775614
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 5.0
    omega_cl: 6.240251469155714
    order: 1
