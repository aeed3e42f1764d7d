# Multibody hydraulic vehicle V7 "worst-corner" of thesis Table A.3: mass x1.2, bore x0.8, friction x0.8, geometry long-front.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V7
  noise_sigma: 0.002
