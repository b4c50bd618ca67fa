# sim_node parameters (defaults). ros2 run lifespan_sim sim_node --ros-args --params-file <this file>
sim_node:
  ros__parameters:
    task: object_moving       # object_moving | door_opening
    tool: tool1               # built-in id or tool YAML path (settable at run time)
    seed: 0                   # the node's random stream (reset with seed < 0 continues it)
    gui: false
    control_period_s: 0.0     # 0 = the task's own: object_moving 0.25 s, door_opening 0.5 s
    physics_hz: 240.0
    envelope: true            # the robot's safety envelope holds in the sim
    envelope_file: ''         # '' = config/safety_envelope.yaml, hardware_node's too
    tool_broken_topic: ''     # e.g. /fea_node/tool_broken: the ledger breaks the tool; '' = never
    tool_friction_min: 0.2
    tool_friction_max: 0.4
    floor_friction_min: 0.4
    floor_friction_max: 0.6
    object_mass_kg_min: 1.8
    object_mass_kg_max: 2.2
    # door_opening instead randomizes tool_friction_min/max and spring_scale_min/max
    # (0.8, 1.2), the factor on the door's and the handle's restoring torques.
