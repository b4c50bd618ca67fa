# Train SAC with the life reward on Object-Moving through the graph.
# lifespan-bringup train_object_moving [--mode processes] --set learner_node.out_dir=out/run
graph: train_object_moving
mode: one_process
task: object_moving
tool: tool1
nodes:
  sim_node:
    physics_hz: 240.0
  fea_node:                   # fast path (full_damage_map false): the learner needs the RUL
    precompute_builtin: false # the graph's tool only, prepared (or read from the cache) at
                              # the first estimate_rul, not the six built-in tools
  learner_node:
    method: ours              # ours | baseline | static | torque
    seed: 0
    timesteps: 15000
    checkpoint_every: 25
    out_dir: out/train_object_moving
    resume: true              # a stopped run continues from its last checkpoint
    tensorboard: true
