# A trained policy's executions in the sim, each with its RUL from fea_node.
# task and tool come from the checkpoint unless set here.
# lifespan-bringup evaluate --set policy_node.checkpoint=out/run/checkpoint.zip
graph: evaluate
mode: one_process
nodes:
  sim_node: {}
  fea_node: {}
  policy_node:
    checkpoint: ''            # required: --set policy_node.checkpoint=PATH
    executions: 100
    seed: 10000
    output: out/evaluate.json
