# Default parameters of the steertune_ros nodes (ros2 run ... --ros-args --params-file this).
# autotune loads this file unless --params-file names another. Vehicle-specific values to check
# before a real run: the articulation range (angle_min/angle_max, one block for every node), the
# ramp's highest start and the valve limit (can_bridge v_max_ma).
/**:
  ros__parameters:
    angle_min: -0.7     # mechanical articulation range [rad]
    angle_max: 0.7
    margin: 0.1         # distance kept from it: the bridge's hard window, the experiments' window
can_bridge:
  ros__parameters:
    vehicle_name: ""    # which vehicle this is (recorded, shown in the run report)
    v_max_ma: 550.0     # valve current of a full command [mA]: the vehicle's valve limit
    cmd_timeout: 0.1
    sensor_timeout: 0.1
ramp_experiment:
  ros__parameters:
    start: 0.3
    slope: 0.015
step_experiment:
  ros__parameters:
    repeats: 4          # fewest steps per direction: each narrows the delay/lag split by ~1/sqrt(n)
    repeats_max: 10     # more rounds of steps, up to this, while the predicted delay error
    delay_se: 0.005     # exceeds this standard error [s] (a noisy sensor, a small gain)
    wave: true          # ...or, in their place, a square wave across the deadband (u_step either
                        # way about the start angle, within travel_limit) until it is reached
    lag_rse: 0.025      # and the lag's standard error is this fraction of the lag
    u_step: 0.8
    u_step_low: 0.4     # the first repeat: a second valve current for the flow line (deadband)
    duration: 2.5
    travel_limit: 0.3
controller:
  ros__parameters:
    angle_timeout: 0.1
    reference_min: -0.45
    reference_max: 0.45
