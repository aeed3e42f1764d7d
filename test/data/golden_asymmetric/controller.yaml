controller:
  ros__parameters:
    b0: 0.9501971811118792
    deadband_neg: 0.4105337429552898
    deadband_pos: 0.5284839750181303
    deadband_stop_neg: 0.4105337429552898
    deadband_stop_pos: 0.5284839750181303
    g: 0.1
    gain_scale_neg: 1.0
    gain_scale_pos: 1.0
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 7.965793368643143
    order: 1
