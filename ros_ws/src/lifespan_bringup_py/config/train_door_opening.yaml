# Train SAC with the life reward on Door-Opening through the graph (the paper's E = 2500).
graph: train_door_opening
mode: one_process
task: door_opening
tool: tool1
nodes:
  sim_node: {}
  fea_node: {}
  learner_node:
    method: ours
    seed: 0
    timesteps: 20000
    episodes: 2500
    checkpoint_every: 25
    out_dir: out/train_door_opening
    resume: true
    tensorboard: true
