controller:
  ros__parameters:
    b0: 0.9507067634174737
    deadband_neg: 0.4195580415786703
    deadband_pos: 0.5412118589917952
    deadband_stop_neg: 0.4195580415786703
    deadband_stop_pos: 0.5412118589917952
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 2.0
    omega_cl: 10.168478675187778
    order: 1
