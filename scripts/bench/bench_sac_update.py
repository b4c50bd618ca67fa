"""
One SAC gradient step at batch 32: stable-baselines3 against the same maths in plain torch.

Same networks (SB3's default MLP actor and twin critics, copied), same optimisers (Adam),
same losses, one torch thread, measured in one run, side by side:

- ``sb3 train(1)``: ``SAC.train(gradient_steps=1, batch_size=32)`` as ``learn`` calls it
  (the replay sample, three losses and optimiser steps, the polyak update, the logger);
- ``sb3 train(1), project buffer``: the same with the project's lifespan replay buffer;
- ``plain torch``: the update written out on tensors (a batch drawn from tensors already
  on the device, ``torch._foreach`` polyak, no ``.item()`` synchronisation);
- the parts of SB3's step on their own: the replay sample, the polyak update.

Run: env/run.sh python scripts/bench/bench_sac_update.py [--updates 2000]
"""

import argparse
import copy
import platform
import sys
import time

import gymnasium as gym
from lifespan_policy.train import make_sac, TrainConfig
import lifespan_sim  # noqa: F401  (registers the envs)
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update
import torch
import torch.nn.functional as F


def fill(sac, n, rng):
    obs_dim = sac.observation_space.shape[0]
    act_dim = sac.action_space.shape[0]
    for _ in range(n):
        sac.replay_buffer.add(rng.normal(size=(1, obs_dim)), rng.normal(size=(1, obs_dim)),
                              rng.uniform(-1, 1, size=(1, act_dim)), rng.normal(size=1),
                              np.array([False]), [{}])


def per_call(fn, n):
    fn()                                        # warm-up
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return 1e3 * (time.perf_counter() - t0) / n


class PlainSac:
    """The SAC update of SB3's networks (deep copies), without SB3 around it."""

    def __init__(self, sac, data, batch_size=32, tau=0.005, gamma=0.99):
        self.actor = copy.deepcopy(sac.actor)
        self.critic = copy.deepcopy(sac.critic)
        self.target = copy.deepcopy(sac.critic_target)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=3e-4, foreach=True)
        self.critic_opt = torch.optim.Adam(self.critic.parameters(), lr=3e-4, foreach=True)
        self.log_alpha = torch.zeros(1, requires_grad=True)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=3e-4)
        self.target_entropy = -float(sac.action_space.shape[0])
        self.data, self.batch_size, self.tau, self.gamma = data, batch_size, tau, gamma
        self.params = list(self.critic.parameters())
        self.target_params = list(self.target.parameters())

    def update(self):
        obs, act, nxt, rew, done = self.data
        idx = torch.randint(0, obs.shape[0], (self.batch_size,))
        o, a, n, r, d = obs[idx], act[idx], nxt[idx], rew[idx], done[idx]
        pi, logp = self.actor.action_log_prob(o)
        logp = logp.reshape(-1, 1)
        alpha_loss = -(self.log_alpha * (logp + self.target_entropy).detach()).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():
            na, nlogp = self.actor.action_log_prob(n)
            nq = torch.min(torch.cat(self.target(n, na), dim=1), dim=1, keepdim=True)[0]
            y = r + (1 - d) * self.gamma * (nq - alpha * nlogp.reshape(-1, 1))
        q1, q2 = self.critic(o, a)
        critic_loss = 0.5 * (F.mse_loss(q1, y) + F.mse_loss(q2, y))
        self.critic_opt.zero_grad()
        critic_loss.backward()
        self.critic_opt.step()
        qpi = torch.min(torch.cat(self.critic(o, pi), dim=1), dim=1, keepdim=True)[0]
        actor_loss = (alpha * logp - qpi).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        self.polyak()

    @torch.no_grad()
    def polyak(self):
        torch._foreach_mul_(self.target_params, 1.0 - self.tau)
        torch._foreach_add_(self.target_params, self.params, alpha=self.tau)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--updates', type=int, default=2000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rng = np.random.default_rng(0)
    env = gym.make('lifespan/ObjectMoving-v0')
    sac = SAC('MlpPolicy', env, batch_size=32, learning_starts=0, seed=0, device='cpu')
    sac.set_logger(configure(None, []))
    fill(sac, 2000, rng)
    project = make_sac(TrainConfig(method='ours', seed=0), env)
    project.set_logger(configure(None, []))
    fill(project, 2000, rng)
    buf = sac.replay_buffer
    n = buf.pos
    data = (torch.as_tensor(buf.observations[:n, 0], dtype=torch.float32),
            torch.as_tensor(buf.actions[:n, 0], dtype=torch.float32),
            torch.as_tensor(buf.next_observations[:n, 0], dtype=torch.float32),
            torch.as_tensor(buf.rewards[:n], dtype=torch.float32),
            torch.as_tensor(buf.dones[:n], dtype=torch.float32))
    plain = PlainSac(sac, data)
    rows = [
        ('sb3 train(1)', per_call(lambda: sac.train(1, 32), args.updates)),
        ('sb3 train(1), project buffer', per_call(lambda: project.train(1, 32),
                                                  args.updates)),
        ('plain torch', per_call(plain.update, args.updates)),
        ('  sb3 replay sample', per_call(lambda: buf.sample(32), args.updates)),
        ('  project replay sample', per_call(lambda: project.replay_buffer.sample(32),
                                             args.updates)),
        ('  sb3 polyak_update', per_call(lambda: polyak_update(
            sac.critic.parameters(), sac.critic_target.parameters(), 0.005), args.updates)),
        ('  foreach polyak', per_call(plain.polyak, args.updates)),
    ]
    print('machine: %s, Python %s, torch %s, 1 torch thread, batch 32, %d updates each'
          % (platform.machine(), platform.python_version(), torch.__version__, args.updates))
    base = rows[0][1]
    for name, ms in rows:
        print('%-32s %7.3f ms  %5.2fx sb3' % (name, ms, ms / base))
    env.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
