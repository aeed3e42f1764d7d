"""Pure numpy/scipy algorithm core: no rclpy import anywhere below this package."""
