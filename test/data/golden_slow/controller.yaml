controller:
  ros__parameters:
    b0: 0.323855294532257
    deadband_neg: 0.48721144741328626
    deadband_pos: 0.48721268121719147
    deadband_stop_neg: 0.48721144741328626
    deadband_stop_pos: 0.48721268121719147
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1206686416466538
    order: 2
