# Multibody hydraulic vehicle V5 "wide-valve" of thesis Table A.3: valve nominal flow x1.2.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V5
  noise_sigma: 0.002
