controller:
  ros__parameters:
    b0: 0.32328501399562987
    deadband_neg: 0.48827609639432945
    deadband_pos: 0.48544029118518023
    deadband_stop_neg: 0.48827609639432945
    deadband_stop_pos: 0.48544029118518023
    g: 0.1
    half_gain: true
    input_delay: 0
    k_eso: 3.0
    omega_cl: 1.1206765325277295
    order: 2
