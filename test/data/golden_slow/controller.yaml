controller:
  ros__parameters:
    b0: 0.3179626561607832
    deadband_neg: 0.48908126371950045
    deadband_pos: 0.4878913813910929
    deadband_stop_neg: 0.48908126371950045
    deadband_stop_pos: 0.4878913813910929
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1107861967143093
    order: 2
