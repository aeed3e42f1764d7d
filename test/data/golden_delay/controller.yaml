controller:
  ros__parameters:
    b0: 0.28978259568604764
    deadband_neg: 0.5940000000000001
    deadband_pos: 0.5940000000000001
    deadband_stop_neg: 0.551191171152312
    deadband_stop_pos: 0.550185625226651
    g: 0.1
    half_gain: true
    input_delay: 17
    k_eso: 2.5
    omega_cl: 7.050429332435452
    order: 1
