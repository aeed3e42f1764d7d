controller:
  ros__parameters:
    b0: 0.2031142247438204
    deadband_neg: 0.592515
    deadband_pos: 0.5940000000000001
    deadband_stop_neg: 0.5512023661097742
    deadband_stop_pos: 0.5500900962029187
    g: 0.1
    half_gain: true
    input_delay: 17
    k_eso: 3.0
    omega_cl: 4.326748710922226
    order: 1
