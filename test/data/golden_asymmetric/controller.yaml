controller:
  ros__parameters:
    b0: 0.9509877113025482
    deadband_neg: 0.411638162345824
    deadband_pos: 0.5289391796311973
    deadband_stop_neg: 0.411638162345824
    deadband_stop_pos: 0.5289391796311973
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
