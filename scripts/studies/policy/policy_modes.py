"""
A trained run's policy with deterministic and with sampled actions, on the same trials.

``lifespan-evaluate`` takes the deterministic action (tanh of the Gaussian's mean). A
policy that succeeds in training (sampled actions) can fail deterministically when the
mean saturates the action bound. This runs ``--trials`` Object-Moving trials of a run's
``checkpoint.zip`` both ways (task only, no FEA) and prints the success of each and the
share of action components at the bound (|a| > 0.99) in each mode.

Run::

    env/run.sh python scripts/studies/policy/policy_modes.py \
        out/grid_b256/object_moving_tool3_ours_b256_s0 \
        --tool tool3
"""

import argparse
import io
import pathlib
import zipfile

import gymnasium as gym
import lifespan_sim  # noqa: F401  (registers the envs)
import numpy as np
from stable_baselines3 import SAC
import torch


def run_trials(sac, tool: str, trials: int, deterministic: bool, seed: int = 10_000):
    """Return (success rate, share of action components at the bound)."""
    env = gym.make('lifespan/ObjectMoving-v0', tool=tool)
    wins, saturated, actions = 0, 0, 0
    for i in range(trials):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            action, _ = sac.predict(obs, deterministic=deterministic)
            saturated += int((np.abs(action) > 0.99).sum())
            actions += action.size
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins += bool(info['task_success'])
    env.close()
    return wins / trials, saturated / max(actions, 1)


def main(argv=None) -> None:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('run', type=pathlib.Path)
    parser.add_argument('--tool', default='tool1')
    parser.add_argument('--trials', type=int, default=50)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    with zipfile.ZipFile(args.run / 'checkpoint.zip') as zf:
        sac = SAC.load(io.BytesIO(zf.read('model.zip')), device='cpu')
    for deterministic in (True, False):
        success, share = run_trials(sac, args.tool, args.trials, deterministic)
        print('%s: %s actions: success %.2f over %d trials, %.0f%% of action components '
              'at the bound' % (args.run.name, 'deterministic' if deterministic else 'sampled',
                                success, args.trials, 100 * share))


if __name__ == '__main__':
    main()
