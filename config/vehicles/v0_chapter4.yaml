# V0 with what Chapter 4 found on the real vehicle: a 0.17 s transport delay on the valve
# input (Section 4.5.2) and the start/stop hysteresis of Figure 4.8 (Section 4.5.4): the
# solenoid's minimum current lies above the valve's recirculation zone, so motion starts at a
# higher current than the identified deadband, and it releases inside the zone, so on the way
# down the vehicle keeps moving until the flow ends at the zone's edge. The thesis rule fails
# here. Valve units are normalised.
model: multibody
plant:
  vehicle: V0
  delay: 0.17
  solenoid_start: 0.43
  solenoid_stop: 0.35
  noise_sigma: 0.002
