# Multibody hydraulic vehicle V3 "asphalt" of thesis Table A.3: ground friction x1.2.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V3
  noise_sigma: 0.002
