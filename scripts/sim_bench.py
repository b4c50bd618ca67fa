"""
Simulator cost per step next to one SAC update (batch 32), measured in the same run.

Object-Moving (Door-Opening is not built yet): env steps/s and physics substeps/s with
contact recording, then a stable-baselines3 SAC (default MLP, CPU) gradient step on a
batch of 32. Run: env/run.sh python scripts/sim_bench.py
"""

import time

from lifespan_sim.object_moving import ObjectMovingEnv
import numpy as np
from stable_baselines3 import SAC
import torch


def bench_env(n_episodes: int = 5) -> tuple:
    env = ObjectMovingEnv()
    rng = np.random.default_rng(0)
    steps, t_step, t_reset = 0, 0.0, 0.0
    for ep in range(n_episodes):
        t0 = time.perf_counter()
        env.reset(seed=ep)
        t_reset += time.perf_counter() - t0
        done = False
        while not done:
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2) * 0.3 + [0.7, 0.0])
            t_step += time.perf_counter() - t0
            steps += 1
            done = term or trunc
    substeps = steps * env.config.substeps
    env.close()
    return steps / t_step, substeps / t_step, t_step / steps, t_reset / n_episodes


def bench_sac(n_updates: int = 200) -> float:
    torch.set_num_threads(1)
    env = ObjectMovingEnv()
    model = SAC('MlpPolicy', env, batch_size=32, learning_starts=0, verbose=0, seed=0,
                device='cpu')
    rng = np.random.default_rng(0)
    obs = np.zeros(4, dtype=np.float32)
    for _ in range(256):      # a replay buffer of synthetic transitions is enough to time updates
        nxt = rng.normal(size=4).astype(np.float32)
        model.replay_buffer.add(obs[None], nxt[None], rng.uniform(-1, 1, (1, 2)),
                                np.array([-1.0]), np.array([False]), [{}])
        obs = nxt
    from stable_baselines3.common.logger import configure
    model.set_logger(configure(None, []))
    model.train(gradient_steps=5, batch_size=32)
    t0 = time.perf_counter()
    model.train(gradient_steps=n_updates, batch_size=32)
    env.close()
    return (time.perf_counter() - t0) / n_updates


def main() -> None:
    sps, subs, t_step, t_reset = bench_env()
    t_sac = bench_sac()
    print('Object-Moving: %.1f env steps/s, %.0f physics substeps/s with contact recording'
          % (sps, subs))
    print('  %.2f ms per env step, %.2f ms per reset' % (t_step * 1e3, t_reset * 1e3))
    print('SAC update (SB3, batch 32, 1 torch thread): %.2f ms' % (t_sac * 1e3))
    print('simulator / SAC update per step: %.1fx (goal: <= 0.25x)' % (t_step / t_sac))


if __name__ == '__main__':
    main()
