"""rosbag2-compatible MCAP writing and reading; no node logic, no rclpy."""
