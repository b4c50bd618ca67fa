"""
Whether the conditioned RUL measures the strategy, not the contact solver.

Writes docs/fea/convergence.md.
Every scripted strategy (Object-Moving's three front-face offsets with Tools 1-4, the
door's three with Tools 1-3) runs with 5 seeds at 240, 480 and 960 Hz physics. Each
episode's damage is computed raw and conditioned, and, at 240 Hz, also with the cutoff
halved, on the refined mesh, with 10 solver iterations instead of 50, and with the
randomization off (the parameters and the object's start position fixed: what remains
between seeds is noise). Work is in log10 D (the RUL is undefined once D >= 1).

Acceptance per strategy and tool (the load-conditioning issue): median log10 D within 0.3
between 240 and 960 Hz and within 0.15 between 480 and 960 Hz; halving the cutoff, and 10
against 50 solver iterations, move it by <= 0.3; with randomization off the seed-to-seed
spread (max - min) is <= 0.1; and per tool the order of strategies is the same at every
rate (Kendall tau = 1).

Run: env/run.sh python scripts/studies/fea/rul_convergence.py [--seeds 5] [--model plate] \
    [--out FILE]
(about 15 min on one core).
"""

import argparse
import dataclasses
import itertools
import pathlib
import sys
import time

from lifespan_bringup_py.strategies import face_offsets
from lifespan_fea.conditioning import ConditioningConfig
from lifespan_fea.mesh import MeshConfig
from lifespan_fea.rul import estimate_rul, FeaConfig, MODELS, ToolModel
from lifespan_fea.service import default_cache_dir
from lifespan_sim.door_opening import DOOR_FIXED, DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import FIXED, ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, push_at_offset, run_actions
from lifespan_tools.tool import load_tool
import numpy as np

RATES = (240.0, 480.0, 960.0)
OM_TOOLS = ('tool1', 'tool2', 'tool3', 'tool4')
DOOR_TOOLS = ('tool1', 'tool2', 'tool3')
ROOT = pathlib.Path(__file__).resolve().parents[3]


FAILED = []


def log_d(model, history) -> float:
    """log10 D of one episode; NaN (and counted) when the FEA refuses the history."""
    try:
        d = estimate_rul(model, history).max_damage
    except ValueError as exc:           # e.g. a contact point off the tool
        FAILED.append(str(exc))
        return float('nan')
    return float(np.log10(d)) if d > 0 else -np.inf


def strategies(tool_id):
    """(task, name, runner(env, seed) -> history) of every strategy of ``tool_id``."""
    out = []
    offsets = face_offsets(load_tool(tool_id))
    for frac, u in offsets.items():
        out.append(('om', 'push %+.1f' % frac,
                    lambda env, seed, u=u: push_at_offset(env, u, seed)['history']))
    if tool_id in DOOR_TOOLS:
        for name, actions in DOOR_STRATEGIES.items():
            out.append(('door', name,
                        lambda env, seed, a=actions: run_actions(env, a, seed)['history']))
    return out


def make_env(task, tool_id, hz, randomize=True, iterations=None):
    if task == 'om':
        cfg = ObjectMovingConfig(tool=tool_id, physics_hz=hz)
        if not randomize:
            # Off means everything the seed draws: the parameters and the start position.
            low, high = cfg.object_start_low_m, cfg.object_start_high_m
            centre = tuple(0.5 * (lo + hi) for lo, hi in zip(low, high))
            cfg = dataclasses.replace(cfg, randomization=FIXED, object_start_low_m=centre,
                                      object_start_high_m=centre)
        env = ObjectMovingEnv(cfg)
    else:
        cfg = DoorOpeningConfig(tool=tool_id, physics_hz=hz)
        if not randomize:
            cfg = dataclasses.replace(cfg, randomization=DOOR_FIXED)
        env = DoorOpeningEnv(cfg)
    if iterations is not None:
        env.client.setPhysicsEngineParameter(numSolverIterations=int(iterations))
    return env


def study(seeds, model='plane_stress'):
    rows = {}
    for tool_id in OM_TOOLS:
        base = ToolModel.from_id(tool_id, FeaConfig(model=model), cache_dir=default_cache_dir())
        half = ToolModel(base.tool, FeaConfig(conditioning=ConditioningConfig(
            cutoff_hz=0.5 * base.cutoff_hz), model=model), cache_dir=base.cache_path.parent)
        fine = ToolModel(base.tool, FeaConfig(mesh=MeshConfig.of_size(0.0018), model=model),
                         cache_dir=base.cache_path.parent)
        raw = ToolModel(base.tool, FeaConfig(conditioning=ConditioningConfig(mode='raw'),
                                             model=model), cache_dir=base.cache_path.parent)
        for task, name, run in strategies(tool_id):
            r = rows.setdefault((tool_id, name), {k: [] for k in (
                'raw240', 'raw960', 240.0, 480.0, 960.0, 'half', 'fine', 'iter10', 'fixed')})
            for hz in RATES:
                env = make_env(task, tool_id, hz)
                for seed in seeds:
                    h = run(env, seed)
                    r[hz].append(log_d(base, h))
                    if hz in (240.0, 960.0):
                        r['raw%d' % hz].append(log_d(raw, h))
                    if hz == 240.0:
                        r['half'].append(log_d(half, h))
                        r['fine'].append(log_d(fine, h))
                env.close()
            env = make_env(task, tool_id, 240.0, iterations=10)
            r['iter10'] = [log_d(base, run(env, seed)) for seed in seeds]
            env.close()
            env = make_env(task, tool_id, 240.0, randomize=False)
            r['fixed'] = [log_d(base, run(env, seed)) for seed in seeds]
            env.close()
            print('%s %-32s done (%.0f s)' % (tool_id, name, time.perf_counter() - T0),
                  file=sys.stderr, flush=True)
    return rows


def kendall_tau(a, b) -> float:
    pairs = list(itertools.combinations(range(len(a)), 2))
    if not pairs:
        return 1.0
    s = sum(np.sign(a[i] - a[j]) * np.sign(b[i] - b[j]) for i, j in pairs)
    return float(s) / len(pairs)


def report(rows, seeds, model='plane_stress') -> str:
    med = {k: {q: float(np.nanmedian(v)) for q, v in r.items()} for k, r in rows.items()}
    title = '' if model == 'plane_stress' else ' (FEA model: %s, with bending)' % model
    lines = ['# Does the RUL converge under the physics rate?%s' % title, '',
             'Generated by `scripts/studies/fea/rul_convergence.py%s` (%d seeds, '
             'randomization on unless '
             'stated). Median log10 D of one episode; D is the Miner damage of the weakest '
             'element. "raw" is the unconditioned substep history (signed stress in '
             'both). Conditioned: Gaussian low-pass at the default cutoff (at '
             'most f1/4), 200 Hz grid, zero ends. Pass marks follow the acceptance of the '
             'load-conditioning issue.' % (
                 '' if model == 'plane_stress' else ' --model ' + model, len(seeds)), '',
             '| tool | strategy | raw 240 | raw 960 | 240 | 480 | 960 | Δ240–960 (≤0.3) '
             '| Δ480–960 (≤0.15) | Δ half cutoff (≤0.3) | Δ refined mesh | Δ 10 iterations '
             '(≤0.3) | seed spread, DR off (≤0.1) |',
             '|' + '---|' * 13]
    passed = {}
    for (tool_id, name), m in med.items():
        r = rows[(tool_id, name)]
        spread = float(np.nanmax(r['fixed']) - np.nanmin(r['fixed']))
        checks = [abs(m[960.0] - m[240.0]) <= 0.3, abs(m[960.0] - m[480.0]) <= 0.15,
                  abs(m['half'] - m[240.0]) <= 0.3, abs(m['iter10'] - m[240.0]) <= 0.3,
                  spread <= 0.1]
        passed[(tool_id, name)] = checks

        def mark(ok):
            return ' ✓' if ok else ' ✗'
        lines.append('| %s | %s | %.2f | %.2f | %.2f | %.2f | %.2f | %+.2f%s | %+.2f%s | %+.2f%s '
                     '| %+.2f | %+.2f%s | %.2f%s |' % (
                         tool_id, name, m['raw240'], m['raw960'], m[240.0], m[480.0], m[960.0],
                         m[960.0] - m[240.0], mark(checks[0]), m[960.0] - m[480.0],
                         mark(checks[1]), m['half'] - m[240.0], mark(checks[2]),
                         m['fine'] - m[240.0], m['iter10'] - m[240.0], mark(checks[3]),
                         spread, mark(checks[4])))
    lines += ['', '## Strategy order per rate (Kendall tau against 960 Hz; 1 = same order)', '',
              '| tool | task | 240 Hz | 480 Hz |', '|---|---|---|---|']
    for tool_id in OM_TOOLS:
        for task, prefix in (('Object-Moving', 'push'), ('Door-Opening', None)):
            keys = [k for k in med
                    if k[0] == tool_id and k[1].startswith('push') == (prefix == 'push')]
            if len(keys) < 2:
                continue
            ref = [med[k][960.0] for k in keys]
            lines.append('| %s | %s | %.2f | %.2f |' % (
                tool_id, task, kendall_tau([med[k][240.0] for k in keys], ref),
                kendall_tau([med[k][480.0] for k in keys], ref)))
    n = len(passed)
    labels = ('Δ240–960', 'Δ480–960', 'half cutoff', 'iterations', 'seed spread')
    lines += ['', 'Passing: ' + ', '.join('%s %d/%d' % (label, sum(c[i] for c in passed.values()),
                                                        n) for i, label in enumerate(labels))]
    lines += ['', 'Episodes the FEA refused (a contact point off the tool, counted, left out '
              'of the medians): %d%s' % (len(FAILED), (', e.g. ' + FAILED[0]) if FAILED else '')]
    return '\n'.join(lines) + '\n'


T0 = time.perf_counter()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=5)
    parser.add_argument('--out', default=None,
                        help='default: docs/fea/convergence.md (convergence_plate.md for plate)')
    parser.add_argument('--model', default='plane_stress', choices=MODELS,
                        help='the FEA model (plate: with bending)')
    args = parser.parse_args()
    seeds = list(range(args.seeds))
    if args.out is None:
        args.out = str(ROOT / 'docs' / 'fea' / ('convergence.md' if args.model == 'plane_stress'
                                                else 'convergence_%s.md' % args.model))
    text = report(study(seeds, args.model), seeds, args.model)
    pathlib.Path(args.out).write_text(text)
    print(text)


if __name__ == '__main__':
    main()
