controller:
  ros__parameters:
    b0: 0.49184658031743106
    deadband_neg: 0.4442826981806151
    deadband_pos: 0.444912912014647
    deadband_stop_neg: 0.4442826981806151
    deadband_stop_pos: 0.444912912014647
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 4.0
    omega_cl: 6.240251469155714
    order: 1
