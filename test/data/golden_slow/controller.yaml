controller:
  ros__parameters:
    b0: 0.3224309572871936
    deadband_neg: 0.4862025
    deadband_pos: 0.48528374999999996
    deadband_stop_neg: 0.4862025
    deadband_stop_pos: 0.48528374999999996
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1172117688138419
    order: 2
