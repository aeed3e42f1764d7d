controller:
  ros__parameters:
    b0: 0.49182657314526484
    deadband_neg: 0.4728944199565539
    deadband_pos: 0.4741114121547709
    deadband_stop_neg: 0.4728944199565539
    deadband_stop_pos: 0.4741114121547709
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.5
    omega_cl: 7.965793368643143
    order: 1
