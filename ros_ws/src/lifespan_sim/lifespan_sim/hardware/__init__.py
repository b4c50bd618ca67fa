"""The real-robot path: safety envelope, UR5e through ur_rtde, perception (no rclpy)."""
