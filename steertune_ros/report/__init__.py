"""Run reports: the thesis's figures for a recorded run (no rclpy; matplotlib Agg)."""
