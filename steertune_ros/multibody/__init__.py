"""Test environment 2: the hydraulic multibody articulated vehicle of thesis Appendix A.

MuJoCo owns the rigid bodies, the articulation joint and the cylinders' geometry
(`mechanics`); the hydraulic circuit that moves them is the package's own numpy code
(`hydraulics`); `vehicle` steps the two together behind the simulated-plant interface the
synthetic plants have, so the experiments, the node stack and the benches run on it unchanged.
No rclpy here.
"""
