controller:
  ros__parameters:
    b0: 0.41364813004641393
    deadband_neg: 0.4730759394852818
    deadband_pos: 0.47405277371455445
    deadband_stop_neg: 0.4730759394852818
    deadband_stop_pos: 0.47405277371455445
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.5
    omega_cl: 7.050429332435452
    order: 1
