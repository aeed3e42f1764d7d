controller:
  ros__parameters:
    b0: 0.3179116435708547
    deadband_neg: 0.4892436258351066
    deadband_pos: 0.4879380639908103
    deadband_stop_neg: 0.4892436258351066
    deadband_stop_pos: 0.4879380639908103
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1106085667961274
    order: 2
