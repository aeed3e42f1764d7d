# Multibody hydraulic vehicle V6 "lively-corner" of thesis Table A.3: mass x0.8, friction x1.2, geometry short-sym.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V6
  noise_sigma: 0.002
