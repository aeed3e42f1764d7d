controller:
  ros__parameters:
    b0: 0.3224855649597475
    deadband_neg: 0.4838904206830866
    deadband_pos: 0.4866147539694771
    deadband_stop_neg: 0.4838904206830866
    deadband_stop_pos: 0.4866147539694771
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1232642077588664
    order: 2
