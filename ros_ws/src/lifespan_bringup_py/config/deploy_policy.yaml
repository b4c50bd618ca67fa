# A trained policy on the UR5e through hardware_node (Object-Moving). Read
# docs/hardware/bringup_checklist.md first: the UR safety configuration is the real limit.
# lifespan-bringup deploy_policy --set policy_node.checkpoint=PATH \
#     --set hardware_node.robot_ip=192.168.1.10 --set hardware_node.calibration_file=table.json
# Dry run without hardware: --set hardware_node.fake_robot=true
graph: deploy_policy
mode: processes               # the arm's node in its own process
task: object_moving
tool: tool1
nodes:
  hardware_node:
    robot_ip: ''
    calibration_file: ''
    envelope_file: ''         # '' = the shipped safety envelope
  policy_node:
    checkpoint: ''            # required
    executions: 1
    estimate_rul: false       # no contact sensing on the real tool
    output: out/deploy.json
