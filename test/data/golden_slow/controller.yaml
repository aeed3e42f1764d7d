controller:
  ros__parameters:
    b0: 0.3201901392845296
    deadband_neg: 0.4861746150504526
    deadband_pos: 0.48606070414492925
    deadband_stop_neg: 0.4861746150504526
    deadband_stop_pos: 0.48606070414492925
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1157087289982655
    order: 2
