# V0 with what Chapter 4 found on the real vehicle: a 0.17 s transport delay on the valve
# input (Section 4.5.2) and a solenoid minimum-current threshold with start/stop hysteresis
# (Section 4.5.4), beside the recirculation zone of the valve. The thesis rule fails here.
model: multibody
plant:
  vehicle: V0
  delay: 0.17
  solenoid_start: 0.54
  solenoid_stop: 0.50
  noise_sigma: 0.002
