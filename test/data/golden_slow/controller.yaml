controller:
  ros__parameters:
    b0: 0.31630920619867775
    deadband_neg: 0.49015566259557586
    deadband_pos: 0.4893987114465817
    deadband_stop_neg: 0.49015566259557586
    deadband_stop_pos: 0.4893987114465817
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1054775448718448
    order: 2
