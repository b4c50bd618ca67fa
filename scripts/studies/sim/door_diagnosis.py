"""
Why SAC does not learn Door-Opening: plain SB3 SAC on the shipped env, one factor at a time.

Each variant trains SB3's SAC (``MlpPolicy``, none of the project's buffer or wrappers)
on ``lifespan/DoorOpening-v0`` and prints, every ``--every`` steps, the success rate and
median final door angle of the episodes since the last print, then the deterministic
success over ``--trials`` evaluation episodes. One JSON line per print goes to ``--out``.

Variants (``--variant``):

- ``shipped``: SB3's defaults on the shipped env (the time limit is a truncation, so SB3
  bootstraps Q(s_T) there; success terminates, with no bootstrap);
- ``horizon``: the time limit ends the episode for the critic too
  (``handle_timeout_termination=False``): T = 6 is part of the task, so the return of
  holding the door short of the target is 6 steps of reward, not 1 / (1 - gamma) of them;
- ``no_bonus``: ``horizon`` without ``success_bonus``;
- ``shipped_no_bonus``: the shipped time-limit handling without ``success_bonus``;
- ``horizon_norm``: ``horizon`` with observations standardised by SB3's VecNormalize;
- ``horizon_ent``: ``horizon`` with a fixed entropy coefficient of 0.05;
- ``shipped_ent``: the shipped time-limit handling with a fixed entropy coefficient 0.05;
- ``horizon_ent10``: ``horizon`` with a fixed entropy coefficient of 0.1;
- ``horizon_ent_lr1e4``: ``horizon_ent`` with a learning rate of 1e-4 (SB3: 3e-4);
- ``horizon_ent_tau1e3``: ``horizon_ent`` with a slower target network (tau 0.001; SB3:
  0.005);
- ``horizon_ent_extra6``: ``horizon_ent`` with ``success_extra=6`` (one more unit of
  reward per step of the horizon on success).

With ``--window-trials N`` every print also gives the deterministic success of the policy
at that moment over N evaluation episodes (a learn-then-lose shows there first).

Usage::

    env/run.sh python scripts/studies/sim/door_diagnosis.py --variant horizon --steps 15000 \
        --out out/door_diagnosis/horizon_s0.jsonl
"""

import argparse
import json
import os

import gymnasium as gym
import lifespan_sim  # noqa: F401  (registers the envs)
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
import torch

VARIANTS = {
    'shipped': ({}, True),
    'horizon': ({}, False),
    'no_bonus': ({'success_bonus': False}, False),
    'shipped_no_bonus': ({'success_bonus': False}, True),
    'horizon_norm': ({}, False),
    'horizon_ent': ({}, False),
    'shipped_ent': ({}, True),
    'horizon_ent10': ({}, False),
    'horizon_ent_lr1e4': ({}, False),
    'horizon_ent_tau1e3': ({}, False),
    'horizon_ent_extra6': ({'success_extra': 6.0}, False),
}
#: SAC options of a variant beyond SB3's defaults.
SAC_OPTIONS = {'horizon_ent': {'ent_coef': 0.05}, 'shipped_ent': {'ent_coef': 0.05},
               'horizon_ent10': {'ent_coef': 0.1},
               'horizon_ent_lr1e4': {'ent_coef': 0.05, 'learning_rate': 1e-4},
               'horizon_ent_tau1e3': {'ent_coef': 0.05, 'tau': 0.001},
               'horizon_ent_extra6': {'ent_coef': 0.05}}
#: Variants that standardise observations (VecNormalize, observations only).
NORMALISED = ('horizon_norm',)


class Curve(BaseCallback):
    """Prints success and final door angle of the episodes of each window of steps."""

    def __init__(self, every: int, out, window_eval=None):
        super().__init__()
        self.every, self.out, self.window_eval = every, out, window_eval
        self.success, self.angles = [], []

    def _on_step(self) -> bool:
        for info, done, obs in zip(self.locals['infos'], self.locals['dones'],
                                   self.locals['new_obs']):
            if done:
                final = info.get('terminal_observation', obs)
                self.success.append(bool(info.get('task_success', False)))
                self.angles.append(float(final[4]))
        if self.num_timesteps % self.every == 0 and self.success:
            row = {'timesteps': self.num_timesteps, 'episodes': len(self.success),
                   'success': float(np.mean(self.success)),
                   'median_angle_rad': float(np.median(self.angles))}
            if self.window_eval is not None:
                row.update(self.window_eval(self.model))
            print(json.dumps(row), flush=True)
            self.out.write(json.dumps(row) + '\n')
            self.out.flush()
            self.success, self.angles = [], []
        return True


def evaluate(model, env_kwargs, trials: int, seed: int) -> dict:
    env = gym.make('lifespan/DoorOpening-v0', **env_kwargs)
    norm = model.get_vec_normalize_env()
    wins, angles = 0, []
    for i in range(trials):
        obs, _ = env.reset(seed=10_000 + seed * 1000 + i)
        done = False
        while not done:
            seen = norm.normalize_obs(obs) if norm is not None else obs
            action, _ = model.predict(seen, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins += bool(info['task_success'])
        angles.append(float(obs[4]))
    env.close()
    return {'eval_success': wins / trials, 'eval_median_angle_rad': float(np.median(angles))}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--variant', choices=sorted(VARIANTS), default='shipped')
    parser.add_argument('--tool', default='tool1')
    parser.add_argument('--steps', type=int, default=15_000)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--batch-size', type=int, default=32)
    parser.add_argument('--every', type=int, default=1500)
    parser.add_argument('--trials', type=int, default=30)
    parser.add_argument('--window-trials', type=int, default=0)
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    env_kwargs, bootstrap_limit = VARIANTS[args.variant]
    env_kwargs = dict(env_kwargs, tool=args.tool)
    env = gym.make('lifespan/DoorOpening-v0', **env_kwargs)
    if args.variant in NORMALISED:
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
        env = VecNormalize(DummyVecEnv([lambda: env]), norm_obs=True, norm_reward=False)
    model = SAC('MlpPolicy', env, batch_size=args.batch_size, learning_starts=200,
                seed=args.seed, verbose=0,
                replay_buffer_kwargs={'handle_timeout_termination': bootstrap_limit},
                **SAC_OPTIONS.get(args.variant, {}))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, 'w') as out:
        def window_eval(m):
            return evaluate(m, env_kwargs, args.window_trials, args.seed + 500)

        curve = Curve(args.every, out, window_eval if args.window_trials else None)
        model.learn(args.steps, callback=curve)
        model.save(os.path.splitext(args.out)[0] + '.zip')
        row = dict(evaluate(model, env_kwargs, args.trials, args.seed),
                   variant=args.variant, tool=args.tool, seed=args.seed, steps=args.steps)
        print(json.dumps(row), flush=True)
        out.write(json.dumps(row) + '\n')


if __name__ == '__main__':
    main()
