controller:
  ros__parameters:
    b0: 0.290091034069633
    deadband_neg: 0.59433
    deadband_pos: 0.5941649999999999
    deadband_stop_neg: 0.5504529078112005
    deadband_stop_pos: 0.5508432312504964
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 17
    k_eso: 2.5
    omega_cl: 7.050429332435452
    order: 1
