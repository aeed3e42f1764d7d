controller:
  ros__parameters:
    b0: 0.3189605707526164
    deadband_neg: 0.48601874999999994
    deadband_pos: 0.4851
    deadband_stop_neg: 0.48601874999999994
    deadband_stop_pos: 0.4851
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.107782763904462
    order: 2
