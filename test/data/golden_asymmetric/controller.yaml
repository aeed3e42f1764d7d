controller:
  ros__parameters:
    b0: 0.9501971811118792
    deadband_neg: 0.41054231988100653
    deadband_pos: 0.5284875297849825
    deadband_stop_neg: 0.41054231988100653
    deadband_stop_pos: 0.5284875297849825
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
