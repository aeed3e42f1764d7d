# Multibody hydraulic vehicle V0 "nominal" of thesis Table A.3: the nominal vehicle; it mirrors the real one.
# MuJoCo bodies and the package's hydraulic circuit (steertune_ros/multibody); the sensor noise
# of the thesis's simulation runs (Section 3.6.2). Valve units are normalised.
model: multibody
plant:
  vehicle: V0
  noise_sigma: 0.002
