"""
Simulator cost per step next to one SAC update (batch 32), measured in the same run.

For both tasks: env steps/s and physics substeps/s with contact recording (random actions
around a task-solving direction), the share of a step spent in pybullet's physics alone,
then a stable-baselines3 SAC (default MLP, CPU, one torch thread) gradient step on a batch
of 32. The physics is timed inside the steps (each ``stepSimulation`` call of the
episodes, contacts and all): it is the floor of a step at the task's physics rate, so
"stepSimulation alone / SAC update" says how low "step / SAC update" can go without
changing the physics. Each task's env is timed with the tool-floor pair always on
(``floor_guard`` off, as before 2026-12-22) and filtered while the tool is far above the
floor (the default, :meth:`~lifespan_sim.base.ToolTaskEnv._guard_floor`), alternately,
twice each; the faster of each pair of runs is printed.
Run: env/run.sh python scripts/bench/sim_bench.py
"""

import platform
import time

from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES
import numpy as np
from stable_baselines3 import SAC
from stable_baselines3.common.logger import configure
import torch


def bench_env(env, policy, n_episodes: int = 5) -> dict:
    """Time the env's steps and, inside them, pybullet's ``stepSimulation`` alone."""
    rng = np.random.default_rng(0)
    steps, t_step, t_reset = 0, 0.0, 0.0
    physics = {'s': 0.0, 'on': False}
    step_simulation = env.client.stepSimulation

    def timed_physics():
        t0 = time.perf_counter()
        step_simulation()
        if physics['on']:
            physics['s'] += time.perf_counter() - t0
    env.client.stepSimulation = timed_physics         # what ToolTaskEnv.move calls
    for ep in range(n_episodes):
        t0 = time.perf_counter()
        env.reset(seed=ep)
        t_reset += time.perf_counter() - t0
        done, k = False, 0
        while not done:
            action = policy(k, rng)
            physics['on'] = True
            t0 = time.perf_counter()
            _, _, term, trunc, _ = env.step(action)
            t_step += time.perf_counter() - t0
            physics['on'] = False
            steps, k = steps + 1, k + 1
            done = term or trunc
    return {'steps_s': steps / t_step, 'substeps_s': steps * env.config.substeps / t_step,
            'ms_step': 1e3 * t_step / steps, 'ms_reset': 1e3 * t_reset / n_episodes,
            'ms_physics': 1e3 * physics['s'] / steps, 'physics_share': physics['s'] / t_step}


def bench_sac(env_cls, n_updates: int = 200) -> float:
    torch.set_num_threads(1)
    env = env_cls()
    obs_size = env.observation_space.shape[0]
    action_size = env.action_space.shape[0]
    model = SAC('MlpPolicy', env, batch_size=32, learning_starts=0, verbose=0, seed=0,
                device='cpu')
    rng = np.random.default_rng(0)
    obs = np.zeros(obs_size, dtype=np.float32)
    for _ in range(256):      # synthetic transitions are enough to time updates
        nxt = rng.normal(size=obs_size).astype(np.float32)
        model.replay_buffer.add(obs[None], nxt[None], rng.uniform(-1, 1, (1, action_size)),
                                np.array([-1.0]), np.array([False]), [{}])
        obs = nxt
    model.set_logger(configure(None, []))
    model.train(gradient_steps=5, batch_size=32)
    t0 = time.perf_counter()
    model.train(gradient_steps=n_updates, batch_size=32)
    env.close()
    return 1e3 * (time.perf_counter() - t0) / n_updates


def object_moving_push(k: int, rng: np.random.Generator) -> np.ndarray:
    """Return a push around the task-solving direction (step k of the episode)."""
    return rng.uniform(-1, 1, 2) * 0.3 + [0.7, 0.0]


def door_push(k: int, rng: np.random.Generator) -> np.ndarray:
    """Return step k of the scripted 'press, pull and lift' plan with noise."""
    plan = DOOR_STRATEGIES['press, pull and lift']
    return np.clip(np.asarray(plan[min(k, 5)], float) + rng.uniform(-0.1, 0.1, 3), -1, 1)


def main() -> None:
    tasks = {'Object-Moving': (ObjectMovingEnv, object_moving_push),
             'Door-Opening': (DoorOpeningEnv, door_push)}
    print('machine: %s, %s, torch %s' % (platform.processor() or platform.machine(),
                                         platform.python_version(), torch.__version__))
    for name, (cls, policy) in tasks.items():
        runs = {False: [], True: []}
        for guard in (False, True, False, True):
            env = type(cls.__name__, (cls,), {'floor_guard': guard})()
            runs[guard].append(bench_env(env, policy))
            substeps = env.config.substeps
            env.close()
        sac = bench_sac(cls)
        print('%s (%d substeps/step), SAC update (SB3, batch 32, 1 torch thread) %.2f ms'
              % (name, substeps, sac))
        off, on = (min(runs[g], key=lambda r: r['ms_step']) for g in (False, True))
        for label, r in (('floor pairs always on', off),
                         ('floor pairs guarded (default)', on)):
            print('  %-34s %6.2f ms per env step (%.1f steps/s), of it stepSimulation '
                  '%.2f ms (%.0f%%), %.2f ms per reset; step / SAC update %.2fx, '
                  'stepSimulation alone / SAC update %.2fx' % (
                      label, r['ms_step'], r['steps_s'], r['ms_physics'],
                      100 * r['physics_share'], r['ms_reset'], r['ms_step'] / sac,
                      r['ms_physics'] / sac))
        print('  guarded / always on: %.2fx per step (goal of the step: <= 0.5x an update)'
              % (on['ms_step'] / off['ms_step']))


if __name__ == '__main__':
    main()
