# Multibody hydraulic vehicle V2 "small-bore" of thesis Table A.3: cylinder bore x0.8.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V2
  noise_sigma: 0.002
