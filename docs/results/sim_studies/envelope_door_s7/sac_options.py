"""
Driver of the seed-0 door runs: extra SAC options (JSON, argv[2]) and task overrides.

    env/run.sh python docs/results/sim_studies/envelope_door_s7/sac_options.py \\
        OUT '{"gradient_steps": 4, "seed": 0}' '{"handle_reward": 0.5}'
"""
import json
import sys

from lifespan_policy import runner
from lifespan_policy.train import TrainConfig
import torch

torch.set_num_threads(1)
out, kw = sys.argv[1], json.loads(sys.argv[2])
env = json.loads(sys.argv[3]) if len(sys.argv) > 3 else {}
config = TrainConfig(method='baseline', task='door_opening', tool='tool1',
                     seed=int(kw.pop('seed', 0)), sac_kwargs=kw, env_overrides=env)
runner.run(config, 20000, out, checkpoint_every=250, episodes=2500)
