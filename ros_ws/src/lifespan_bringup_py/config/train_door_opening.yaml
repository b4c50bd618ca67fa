# Train SAC with the life reward on Door-Opening through the graph (the paper's E = 2500).
graph: train_door_opening
mode: one_process
task: door_opening
tool: tool1
nodes:
  sim_node: {}
  fea_node:                   # fast path (full_damage_map false): the learner needs the RUL
    precompute_builtin: false # the graph's tool only, prepared (or read from the cache) at
                              # the first estimate_rul, not the six built-in tools
  learner_node:
    method: ours
    seed: 0
    timesteps: 20000
    episodes: 2500
    checkpoint_every: 25
    out_dir: out/train_door_opening
    resume: true
    tensorboard: true
