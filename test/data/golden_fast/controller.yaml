controller:
  ros__parameters:
    b0: 0.49184658031743106
    deadband_neg: 0.4732576567576118
    deadband_pos: 0.4739289714938631
    deadband_stop_neg: 0.4732576567576118
    deadband_stop_pos: 0.4739289714938631
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 2.5
    omega_cl: 7.965793368643143
    order: 1
