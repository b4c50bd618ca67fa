"""The tool library, the load-history type and the helpers every node shares (no rclpy)."""
