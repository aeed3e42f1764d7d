controller:
  ros__parameters:
    b0: 0.7025698304164939
    deadband_neg: 0.4440331341637293
    deadband_pos: 0.4449541430748076
    deadband_stop_neg: 0.4440331341637293
    deadband_stop_pos: 0.4449541430748076
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 4.0
    omega_cl: 7.965793368643143
    order: 1
