"""
Training-speed benchmark: in-process against the graph, with the FEA against without it.

One run of the same SAC configuration (Object-Moving, Tool1, ``--steps`` steps, updates
from step ``--learning-starts``, method ``baseline``, which records the RUL without
rewarding it, so all four runs follow the same trajectory) in four set-ups, side by side:

- in-process without any RUL (no FEA at all);
- in-process with the FEA at every episode end;
- graph, one process: sim_node and fea_node on an executor in a thread, learner_node's
  adapter calling their services (what the integration tests run);
- graph, three processes: sim_node and fea_node started with ``env/ros2-run``, the
  learner here (what a deployment runs; DDS between processes).

Each line gives steps/s and where the time went: the env (physics + IK), the FEA, the
service calls' overhead (call time minus the env's and the FEA's own time, graph only) and
the rest (SAC's updates, action selection, the buffer). One torch thread. The machine is
shared and noisy: compare the ratios.

With ``--checkpoint RUN/checkpoint.zip`` it also times a trained policy (deterministic,
30 episodes): the env against the FEA per episode, the overhead once training has
converged (early training is exploration: long, violent episodes with many contacts).

Run: env/run.sh python scripts/bench/bench_learning.py [--steps 1500] [--learning-starts 300]
     [--checkpoint out/grid/object_moving_tool1_ours_s0/checkpoint.zip]
"""

import argparse
import os
import pathlib
import subprocess
import sys
import time

import gymnasium as gym
from lifespan_fea.rul import ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_policy.train import (EpisodeRecorder, fea_estimator, make_env, make_sac,
                                   TrainConfig)
from lifespan_tools.history import LoadHistory
import numpy as np
import torch

ROOT = pathlib.Path(__file__).resolve().parents[2]


class Timed(gym.Wrapper):
    """Adds the time spent in the inner env's reset and step to ``clock['env']``."""

    def __init__(self, env, clock):
        super().__init__(env)
        self.clock = clock

    def reset(self, **kwargs):
        t0 = time.perf_counter()
        out = self.env.reset(**kwargs)
        self.clock['env'] += time.perf_counter() - t0
        return out

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.clock['env'] += time.perf_counter() - t0
        return out

    def load_history(self):
        return self.env.load_history()


def timed(fn, clock, key):
    def call(*args):
        t0 = time.perf_counter()
        try:
            return fn(*args)
        finally:
            clock[key] += time.perf_counter() - t0
    return call


def learn(sac, steps):
    t0 = time.perf_counter()
    sac.learn(total_timesteps=steps, callback=EpisodeRecorder())
    return time.perf_counter() - t0


def in_process(config, steps, model, with_fea):
    clock = {'env': 0.0, 'fea': 0.0, 'calls': 0.0}
    env = make_env(config, timed(fea_estimator(model), clock, 'fea') if with_fea else None)
    env.env = Timed(env.env, clock)                     # inside LifespanInfo
    sac = make_sac(config, env)
    wall = learn(sac, steps)
    env.close()
    return wall, clock


def graph(config, steps, cache, external):
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    import threading
    from lifespan_policy.client_node import graph_env
    from rclpy.node import Node
    context = Context()
    rclpy.init(context=context)
    procs, nodes = [], []
    try:
        if external:
            for pkg, exe, params in (('lifespan_sim', 'sim_node', []),
                                     ('lifespan_fea', 'fea_node', [
                                         '-p', 'cache_dir:=%s' % cache,
                                         '-p', 'precompute_builtin:=false'])):
                procs.append(subprocess.Popen(
                    [str(ROOT / 'env' / 'ros2-run'), pkg, exe, '--ros-args'] + params,
                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        else:
            from lifespan_fea.fea_node import FeaNode
            from lifespan_sim.sim_node import SimNode
            nodes = [SimNode(context=context), FeaNode(context=context, parameter_overrides=[
                Parameter('cache_dir', value=str(cache)),
                Parameter('precompute_builtin', value=False)])]
        client = Node('bench_learner', context=context)
        executor = SingleThreadedExecutor(context=context)
        for n in nodes + [client]:
            executor.add_node(n)
        threading.Thread(target=executor.spin, daemon=True).start()
        p = {'task': config.task, 'tool': config.tool, 'reset_service': 'reset',
             'step_service': 'step', 'rul_service': 'estimate_rul',
             'service_timeout_s': 60.0, 'retries': 2}
        env, transport = graph_env(client, p)
        transport.wait(60.0)
        # The in-process runs get their tool model ready-made; fea_node reads its own at
        # the first request (0.3-0.7 s from the disk cache, 5% of a 2,000-step run): ask
        # once, with a history of no contacts, before the clock starts.
        transport.estimate_rul(LoadHistory.from_arrays(
            [0.0, 0.01], np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)),
            min_samples=2))
        clock = {'env': 0.0, 'fea': 0.0, 'calls': 0.0}
        for name in ('reset', 'step'):
            setattr(transport, name, timed(getattr(transport, name), clock, 'calls'))
        env.estimator = timed(env.estimator, clock, 'fea')
        sac = make_sac(config, env)
        wall = learn(sac, steps)
        executor.shutdown()
        for n in nodes + [client]:
            n.destroy_node()
        return wall, clock
    finally:
        for proc in procs:
            proc.terminate()
            proc.wait(timeout=20)
        rclpy.try_shutdown(context=context)


def trained(path, model, episodes=30):
    from lifespan_policy import checkpoint
    sac, state = checkpoint.load_policy(path)
    config = TrainConfig(**state['config'])
    clock = {'env': 0.0, 'fea': 0.0, 'calls': 0.0}
    env = make_env(config, timed(fea_estimator(model), clock, 'fea'))
    env.env = Timed(env.env, clock)
    steps = 0
    for i in range(episodes):
        obs, _ = env.reset(seed=123 if i == 0 else None)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(sac.predict(obs, deterministic=True)[0])
            steps += 1
            done = terminated or truncated
    env.close()
    print('trained policy (%s): %d episodes, %d steps; env %.1f ms/step, FEA %.1f ms per '
          'episode = %.0f%% of the env time' % (
              config.method, episodes, steps, 1e3 * clock['env'] / steps,
              1e3 * clock['fea'] / episodes, 100 * clock['fea'] / clock['env']))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--steps', type=int, default=1500)
    parser.add_argument('--learning-starts', type=int, default=300)
    parser.add_argument('--checkpoint', default='')
    parser.add_argument('--only-trained', action='store_true')
    args = parser.parse_args()
    torch.set_num_threads(1)
    os.environ.setdefault('OMP_NUM_THREADS', '1')
    model = ToolModel.from_id('tool1', cache_dir=default_cache_dir())
    if args.checkpoint:
        trained(args.checkpoint, model)
    if args.only_trained:
        return 0
    rows = []
    for name, method, run in (
            ('in-process, no FEA', 'baseline',
             lambda c: in_process(c, args.steps, model, False)),
            ('in-process, FEA', 'baseline',
             lambda c: in_process(c, args.steps, model, True)),
            ('graph, 1 process', 'baseline',
             lambda c: graph(c, args.steps, default_cache_dir(), False)),
            ('graph, 3 processes', 'baseline',
             lambda c: graph(c, args.steps, default_cache_dir(), True))):
        config = TrainConfig(method=method, seed=0, learning_starts=args.learning_starts)
        wall, clock = run(config)
        env_s = clock['env']
        rows.append((name, wall, clock))
        print('%-20s %6.1f steps/s  wall %6.1f s  env %5.1f s  FEA %5.1f s  calls %5.1f s  '
              'rest (SAC) %5.1f s' % (name, args.steps / wall, wall, env_s, clock['fea'],
                                      clock['calls'], wall - env_s - clock['fea']
                                      - clock['calls']), flush=True)
    base = {name: wall for name, wall, _ in rows}
    print('FEA overhead in-process: %+.1f%% of the wall time without it'
          % (100 * (base['in-process, FEA'] / base['in-process, no FEA'] - 1)))
    env_local = rows[1][2]['env']
    for name, wall, clock in rows[2:]:
        print('%s: %.2fx the in-process steps/s (with FEA); service overhead about %.1f s '
              '(%.2f ms per call: reset/step call time minus the in-process env time)' % (
                  name, base['in-process, FEA'] / wall, clock['calls'] - env_local,
                  1e3 * (clock['calls'] - env_local) / args.steps))
    print('(graph lines: "calls" is the whole reset/step call time, physics included)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
