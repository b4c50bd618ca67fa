# Safety envelope of hardware_node (lifespan_sim.hardware.envelope.SafetyEnvelope).
# Stricter than, never a replacement for, the UR controller's own safety configuration
# (set the real limits on the pendant, under its safety password). Base frame, SI units.
workspace_low_m: [0.10, -0.40, 0.02]
workspace_high_m: [0.80, 0.40, 0.80]
max_tcp_speed_m_s: 0.25     # mean TCP speed of one move; <= 1 m/s is enforced
max_rotation_rad: 0.5       # TCP rotation in one command
max_tcp_force_n: 80.0       # a measured TCP force above this stops the arm
min_move_duration_s: 0.05
max_tcp_turn_rad_s: 1.5     # mean TCP turning rate of one move
max_tilt_rad: 0.35          # orientation envelope: tool axis tilt from the task's ready pose
max_yaw_rad: 1.0            # orientation envelope: turn about the tool axis from the ready pose
