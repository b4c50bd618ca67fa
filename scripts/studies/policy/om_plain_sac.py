"""
Plain SB3 SAC on Object-Moving: the baseline's late collapse, outside the pipeline.

The grid's baseline (task reward only) collapses late on Tool3 (seeds 1 and 2: training
success 0.9 and more, then towards 0; evaluation 0.02 and 0.00) and its critic
overestimates (docs/results/policy_sessions, "Why the baseline collapses"). This trains SB3's SAC
(``MlpPolicy``, SB3's own replay buffer, none of the project's buffer, wrappers or
runner) on ``gymnasium.make('lifespan/ObjectMoving-v0', tool=...)`` with the grid's SAC
settings (B = 32, gamma 0.99, learning_starts 200, a 100k buffer, SB3's automatic
entropy coefficient; the time limit bootstrapped, as the grid does for Object-Moving)
for E episodes. Every ``--every`` episodes one JSON line: the training success of those
episodes, the entropy coefficient, the critic's mean Q over the transitions stored in
that window against their mean reward and the policy's entropy bonus -alpha log pi at
those states (SAC's soft Q adds the discounted bonuses to the rewards, all <= 0 here),
and with ``--window-trials N`` the deterministic success of the policy at that moment.
The last line is the deterministic success over ``--trials`` evaluation episodes.

``--batch-size`` (32, the paper's B) is the diagnostic of the collapse tried here; the
bound on the target critic is ``scripts/studies/policy/critic_bound.py``'s.

Run (one per core)::

    env/run.sh python scripts/studies/policy/om_plain_sac.py --tool tool3 --seed 2 \
        --out out/om_plain_sac/tool3_s2.jsonl
    env/run.sh python scripts/studies/policy/om_plain_sac.py --tool tool3 --seed 2 \
        --batch-size 256 \
        --window-trials 20 --out out/om_plain_sac/tool3_b256_s2.jsonl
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


def evaluate(model, tool: str, trials: int, seed: int) -> float:
    """Return the deterministic success rate over ``trials`` episodes."""
    env = gym.make('lifespan/ObjectMoving-v0', tool=tool)
    wins = 0
    for i in range(trials):
        obs, _ = env.reset(seed=10_000 + seed * 1000 + i)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        wins += bool(info['task_success'])
    env.close()
    return wins / trials


def critic_figures(model, start: int) -> dict:
    """Return the mean Q (the twin critics' min) and reward of the transitions since ``start``."""
    buf = model.replay_buffer
    end = buf.buffer_size if buf.full else buf.pos
    if end <= start:
        return {}
    obs = torch.as_tensor(buf.observations[start:end, 0], dtype=torch.float32)
    act = torch.as_tensor(buf.actions[start:end, 0], dtype=torch.float32)
    alpha = float(torch.exp(model.log_ent_coef.detach()))
    with torch.no_grad():
        q = torch.min(torch.cat(model.critic(obs, act), 1), 1)[0]
        _, logp = model.actor.action_log_prob(obs)
    return {'q_mean': float(q.mean()), 'q_max': float(q.max()),
            'reward_mean': float(buf.rewards[start:end, 0].mean()),
            'entropy_bonus_mean': float((-alpha * logp).mean())}


class Curve(BaseCallback):
    """One JSON line per window of episodes; stops the run after ``episodes``."""

    def __init__(self, episodes: int, every: int, out, window_eval=None):
        super().__init__()
        self.episodes, self.every, self.out, self.window_eval = episodes, every, out, window_eval
        self.done, self.success, self.start = 0, [], 0

    def _on_step(self) -> bool:
        for info, done in zip(self.locals['infos'], self.locals['dones']):
            if done:
                self.done += 1
                self.success.append(bool(info.get('task_success', False)))
        if self.success and len(self.success) >= self.every:
            alpha = float(torch.exp(self.model.log_ent_coef.detach()))
            row = dict({'episodes': self.done, 'timesteps': self.num_timesteps,
                        'success': float(np.mean(self.success)), 'alpha': alpha},
                       **critic_figures(self.model, self.start))
            if self.window_eval is not None:
                row['window_eval_success'] = self.window_eval(self.model)
            print(json.dumps(row), flush=True)
            self.out.write(json.dumps(row) + '\n')
            self.out.flush()
            self.success, self.start = [], self.model.replay_buffer.pos
        return self.done < self.episodes


def main(argv=None) -> None:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--tool', default='tool3')
    parser.add_argument('--seed', type=int, default=2)
    parser.add_argument('--episodes', type=int, default=2500)
    parser.add_argument('--every', type=int, default=250)
    parser.add_argument('--trials', type=int, default=100)
    parser.add_argument('--window-trials', type=int, default=0)
    parser.add_argument('--batch-size', type=int, default=32, help="the paper's B is 32")
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    env = gym.make('lifespan/ObjectMoving-v0', tool=args.tool)
    model = SAC('MlpPolicy', env, batch_size=args.batch_size, gamma=0.99, learning_starts=200,
                buffer_size=100_000, seed=args.seed, verbose=0,
                replay_buffer_kwargs={'handle_timeout_termination': True})
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, 'w') as out:
        def window_eval(m):
            return evaluate(m, args.tool, args.window_trials, args.seed + 500)

        curve = Curve(args.episodes, args.every, out,
                      window_eval if args.window_trials else None)
        model.learn(60_000, callback=curve)
        model.save(os.path.splitext(args.out)[0] + '.zip')
        row = {'eval_success': evaluate(model, args.tool, args.trials, args.seed),
               'tool': args.tool, 'seed': args.seed, 'episodes': curve.done,
               'batch_size': args.batch_size,
               'timesteps': model.num_timesteps}
        print(json.dumps(row), flush=True)
        out.write(json.dumps(row) + '\n')


if __name__ == '__main__':
    main()
