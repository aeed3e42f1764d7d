controller:
  ros__parameters:
    b0: 0.485755882975299
    deadband_neg: 0.47272749999999997
    deadband_pos: 0.47419749999999994
    deadband_stop_neg: 0.47272749999999997
    deadband_stop_pos: 0.47419749999999994
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 2
    k_eso: 2.0
    omega_cl: 10.168478675187778
    order: 1
