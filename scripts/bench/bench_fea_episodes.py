"""
The RUL estimate's cost on simulated episodes, ours against library-only, in one run.

``make bench`` times one synthetic episode (a contact sliding along Tool1's top edge),
which is kinder to the pruning bounds than training's episodes at the default mesh. This
records episodes from the sim as training makes them (Object-Moving pushes around the
solving direction, Object-Moving random actions, Door-Opening pushes with the scripted
plan and noise; Tool1, fixed seeds) and times, per kind of episode:

- (c) ours: ``estimate_rul`` as fea_node runs it (the interval bounds tighten when more
  than ``tighten_above`` elements are left);
- (c) never tightening: the same exact search with ``tighten_above`` out of reach (the
  same answer, for comparison);
- (b) library-only: one ``splu``, a batched solve, ``rainflow`` per element
  (:func:`lifespan_fea.bench.library`), on the first ``--library`` episodes of each kind.

Every way must give the same RUL (relative 1e-9). One BLAS thread (as the nodes run).
Run: OMP_NUM_THREADS=1 env/run.sh python scripts/bench/bench_fea_episodes.py [--episodes 15]
"""

import argparse
import math
import os
import platform
import time

from lifespan_fea import search
from lifespan_fea.bench import library
from lifespan_fea.damage import rul_from_damage
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv
import numpy as np
from sim_bench import door_push, object_moving_push


#: Kinds of episode: the env and the policy (step k, generator) -> action.
KINDS = {'Object-Moving pushes': (ObjectMovingEnv, object_moving_push),
         'Object-Moving random': (ObjectMovingEnv, lambda k, rng: rng.uniform(-1, 1, 2)),
         'Door-Opening pushes': (DoorOpeningEnv, door_push)}


def record(kind: str, n: int, seed: int = 1) -> list:
    """Return the load histories of ``n`` episodes of one kind (those with contacts)."""
    rng = np.random.default_rng(seed)
    cls, policy = KINDS[kind]
    env, out = cls(), []
    for episode in range(n):
        env.reset(seed=episode)
        done, k = False, 0
        while not done:
            _, _, terminated, truncated, _ = env.step(policy(k, rng))
            k, done = k + 1, terminated or truncated
        history = env.load_history()
        if history.n_samples >= 2 and len(history.sample):
            out.append(history)
    env.close()
    return out


def per_episode_ms(fn, histories, repeat: int = 3):
    """Return (mean ms per episode, the RULs)."""
    ruls = [fn(h) for h in histories]               # warm: conditioning kept per times
    t0 = time.perf_counter()
    for _ in range(repeat):
        for h in histories:
            fn(h)
    return 1e3 * (time.perf_counter() - t0) / (repeat * len(histories)), ruls


def never_tightening(model):
    """Return a history's RUL by the same exact search with the interval bounds never used."""
    def estimate(history):
        loads = model.episode_loads(history)
        weakest = search.max_element_damage(loads, tighten_above=10 ** 12)
        return float(rul_from_damage(np.array([weakest.damage]))[0])
    return estimate


def same(a: float, b: float) -> bool:
    """Return True when two RULs agree to 1e-9 (both infinite counts as agreeing)."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= 1e-9 * abs(a)


def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--episodes', type=int, default=15, help='episodes of each kind')
    parser.add_argument('--library', type=int, default=3,
                        help='episodes of each kind also run library-only (about 1 s each)')
    args = parser.parse_args(argv)
    model = ToolModel.from_id('tool1', cache_dir=default_cache_dir())
    print('machine: %s, Python %s, BLAS threads %s; Tool1, %d elements' % (
        platform.machine(), platform.python_version(),
        os.environ.get('OMP_NUM_THREADS', 'default'), model.mesh.n_elements))
    print('| episodes | n | samples (mean) | (c) ms | (c) never tightening ms | '
          '(b) library-only s | (b)/(c) | same RUL |')
    print('|---|---|---|---|---|---|---|---|')
    for kind in KINDS:
        histories = record(kind, args.episodes)
        ours_ms, ours = per_episode_ms(lambda h: estimate_rul(model, h).rul, histories)
        never_ms, never = per_episode_ms(never_tightening(model), histories)
        sub = histories[:args.library]
        t0 = time.perf_counter()
        lib = [library(model, h) for h in sub]
        lib_s = (time.perf_counter() - t0) / max(len(sub), 1)
        agree = all(same(a, b) for a, b in zip(ours, never)) and all(
            same(a, b) for a, b in zip(ours, lib))
        print('| %s | %d | %.0f | %.2f | %.2f | %.3f | %.0f× | %s |' % (
            kind, len(histories), np.mean([h.n_samples for h in histories]), ours_ms,
            never_ms, lib_s, 1e3 * lib_s / ours_ms, 'yes' if agree else 'NO'))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
