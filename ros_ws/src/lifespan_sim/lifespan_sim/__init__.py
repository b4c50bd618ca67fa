"""pybullet UR5e, the tool-use tasks, and the sim and hardware nodes."""
