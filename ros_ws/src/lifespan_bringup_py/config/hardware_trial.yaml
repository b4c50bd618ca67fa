# Serve the hardware trial: hardware_node and fea_node with the damage ledger. Then run
#   lifespan-trial --checkpoint PATH --log trials/tool1_ours_1.jsonl
# against it (docs/hardware/bringup_checklist.md, "Trial protocol").
graph: hardware_trial
mode: processes
task: object_moving
tool: tool1
nodes:
  hardware_node:
    robot_ip: ''              # --set hardware_node.robot_ip=...
    calibration_file: ''
    fake_robot: false
  fea_node:
    ledger_path: trials/ledger.json
