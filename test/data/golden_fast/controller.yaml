controller:
  ros__parameters:
    b0: 0.2956169747585167
    deadband_neg: 0.4612462500000004
    deadband_pos: 0.45466624999999994
    deadband_stop_neg: 0.4541528110989868
    deadband_stop_pos: 0.45451168493806865
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 2.0
    omega_cl: 7.050429332435452
    order: 1
