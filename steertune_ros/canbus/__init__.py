"""CAN protocol (DBC via cantools) and bus construction (python-can); no rclpy."""
