# Multibody hydraulic vehicle V4 "long-front" of thesis Table A.3: geometry long-front (front body 3.0 m, gap 0.6 m).
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V4
  noise_sigma: 0.002
