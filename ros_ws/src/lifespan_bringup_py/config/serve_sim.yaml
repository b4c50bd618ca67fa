# sim_node and fea_node, serving reset/step/estimate_rul to clients of your own
# (lifespan-trial in the sim: add --record /fea_node/record_execution).
graph: serve_sim
mode: one_process
task: object_moving
tool: tool1
nodes:
  sim_node: {}
  fea_node:
    ledger_path: out/sim_ledger.json
