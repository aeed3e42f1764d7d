controller:
  ros__parameters:
    b0: 0.20284781698023333
    deadband_neg: 0.5940000000000001
    deadband_pos: 0.5940000000000001
    deadband_stop_neg: 0.551191171152312
    deadband_stop_pos: 0.550185625226651
    g: 0.1
    half_gain: true
    input_delay: 18
    k_eso: 3.0
    omega_cl: 4.326748710922226
    order: 1
