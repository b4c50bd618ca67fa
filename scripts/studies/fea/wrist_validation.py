"""
RUL from the wrist against RUL from the contacts, episode by episode (docs/fea/wrist_loads.md).

Each episode runs once with ``loads_from='wrench'``: the simulator keeps the contacts'
own loads (``env.contact_history``) beside the loads rebuilt from the flange's F/T
readings at 500 Hz (``env.history``), so both RULs come from the very same episode. With
``--noise`` the sensor's datasheet noise and bias are added (the episode itself does not
change: the sensor draws from its own generator).

Cases: Object-Moving front-face pushes at three offsets (Tools 1-4), trained Object-Moving
policies (``--policy NAME=CHECKPOINT``, Tool1 unless ``NAME`` says ``toolN``), and the
Door-Opening strategies (Tools 1-2).

Usage::

    env/run.sh python scripts/studies/fea/wrist_validation.py --seeds 3 \
        --policy ours=out/grid_e2500/object_moving_tool1_ours_s0/checkpoint.zip \
        --policy baseline=out/grid_e2500/object_moving_tool1_baseline_s0/checkpoint.zip \
        --policy ours_tool2=out/grid_e2500/object_moving_tool2_ours_s0/checkpoint.zip \
        --policy baseline_tool2=out/grid_e2500/object_moving_tool2_baseline_s0/checkpoint.zip \
        --out docs/fea/wrist_loads.md

(the policies of the Object-Moving grid at E = 2,500, seed 0: ``lifespan-reproduce --out
out/grid_e2500 --timesteps 60000 --episodes 2500 --only 'object_moving_tool[12]_[ob]*'``).
"""

import argparse
import dataclasses
import json
import math
import pathlib
import time

from lifespan_bringup_py.strategies import face_offsets
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_policy.checkpoint import load_policy
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, offset_policy
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import load_tool
from lifespan_tools.wrist import FLAGS
import numpy as np


def episode(env, act, seed):
    """Run one episode with ``act(obs) -> action``; return (contacts, rebuilt, flags, ok)."""
    obs, _ = env.reset(seed=seed)
    success = False
    for _ in range(env.config.max_episode_steps):
        obs, _, terminated, truncated, info = env.step(act(obs))
        success = bool(info['task_success'])
        if terminated or truncated:
            break
    flags = np.concatenate(env.wrench_flags) if env.wrench_flags else np.zeros(0, int)
    return (LoadHistory.concat(env.contact_history), LoadHistory.concat(env.history),
            flags, success)


def rul_of(model, history):
    """Return ``(RUL, error)`` of a history (inf when it has no load; NaN if refused)."""
    if history.n_samples < 2 or len(history.sample) == 0:
        return math.inf, ''
    try:
        return estimate_rul(model, history).rul, ''
    except ValueError as exc:           # e.g. a simulator contact off the tool's outline
        return math.nan, str(exc)


def point_error_mm(contacts, rebuilt):
    """
    Median distance (mm) from each rebuilt contact to the simulator's at that time.

    The simulator's is the force-weighted centre of its contacts in the latest substep at
    or before the sensor sample (NaN where there is none).
    """
    if len(rebuilt.sample) == 0 or len(contacts.sample) == 0:
        return math.nan
    size = np.linalg.norm(contacts.force, axis=1)
    total = np.bincount(contacts.sample, size, contacts.n_samples)
    centre = np.stack([np.bincount(contacts.sample, size * contacts.point[:, k],
                                   contacts.n_samples) for k in range(2)], axis=1)
    has = total > 0
    centre[has] /= total[has, None]
    at = np.clip(np.searchsorted(contacts.time, rebuilt.time[rebuilt.sample] + 1e-12,
                                 side='right') - 1, 0, contacts.n_samples - 1)
    err = np.linalg.norm(rebuilt.point[:, :2] - centre[at], axis=1)[has[at]]
    return 1e3 * float(np.median(err)) if len(err) else math.nan


def dex(a, b):
    """Return |log10 a - log10 b| (0 when both are infinite, NaN if either is NaN)."""
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if math.isinf(a) and math.isinf(b):
        return 0.0
    if math.isinf(a) or math.isinf(b):
        return math.inf
    return abs(math.log10(a) - math.log10(b))


def cases(args):
    """Yield (task, tool, strategy, act-factory)."""
    for tool in args.tools:
        offsets = face_offsets(load_tool(tool))
        for fraction, u in offsets.items():
            yield ('object_moving', tool, 'front face %+.1f' % fraction,
                   lambda env, u=u: (lambda obs: offset_policy(obs, u, env.config.max_step_m)))
    for spec in args.policy:
        name, path = spec.split('=', 1)
        tool = next((t for t in ('tool1', 'tool2', 'tool3', 'tool4') if t in name), 'tool1')
        sac, _ = load_policy(path)
        yield ('object_moving', tool, 'policy ' + name,
               lambda env, sac=sac: (lambda obs: sac.predict(obs, deterministic=True)[0]))
    for tool in args.door_tools:
        for name, actions in DOOR_STRATEGIES.items():
            def factory(env, actions=actions):
                steps = iter(actions)
                return lambda obs: np.asarray(next(steps, [0.0, 0.0, 0.0]), dtype=float)
            yield 'door_opening', tool, name, factory


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--tools', nargs='*', default=['tool1', 'tool2', 'tool3', 'tool4'])
    parser.add_argument('--door-tools', nargs='*', default=['tool1', 'tool2'])
    parser.add_argument('--policy', action='append', default=[],
                        help='NAME=CHECKPOINT of a trained Object-Moving policy')
    parser.add_argument('--noise-parts', choices=['both', 'white', 'bias'], default='both',
                        help="which of the sensor's noise the noisy runs get (both: the "
                             'datasheet white noise and bias)')
    parser.add_argument('--smooth-hz', type=float, default=None,
                        help="the wrench's low-pass before the reconstruction (default: "
                             "the task config's wrench_smooth_hz)")
    parser.add_argument('--line-hz', type=float, default=None,
                        help='with noise, the longer low-pass that places the line of action '
                             "(default: the task config's wrench_line_hz; 0: none)")
    parser.add_argument('--cache', default='out/fea_cache')
    parser.add_argument('--out', help='markdown table to write')
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    rows, envs, models = [], {}, {}
    for task, tool, strategy, factory in cases(args):
        if tool not in models:
            models[tool] = ToolModel.from_id(tool, cache_dir=pathlib.Path(args.cache))
        for noise in (False, True):
            key = (task, tool, noise)
            if key not in envs:
                cls, cfg = ((ObjectMovingEnv, ObjectMovingConfig) if task == 'object_moving'
                            else (DoorOpeningEnv, DoorOpeningConfig))
                config = dataclasses.replace(cfg(tool=tool), loads_from='wrench',
                                             wrench_noise=noise)
                if args.smooth_hz is not None:
                    config = dataclasses.replace(config, wrench_smooth_hz=args.smooth_hz)
                if args.line_hz is not None:
                    config = dataclasses.replace(config, wrench_line_hz=args.line_hz)
                envs[key] = cls(config)
                wrist = envs[key].wrist()
                if noise and args.noise_parts == 'white':
                    wrist.noise = dataclasses.replace(wrist.noise, force_bias_n=0.0,
                                                      torque_bias_nm=0.0)
                elif noise and args.noise_parts == 'bias':
                    wrist.noise = dataclasses.replace(wrist.noise, force_sigma_n=0.0,
                                                      torque_sigma_nm=0.0)
            env = envs[key]
            for seed in range(args.seeds):
                contacts, rebuilt, flags, success = episode(env, factory(env), seed)
                touched = flags != FLAGS.index('none')
                flagged = float(np.mean(flags[touched] != FLAGS.index('ok'))) \
                    if touched.any() else 0.0
                (r_c, e_c), (r_w, e_w) = rul_of(models[tool], contacts), rul_of(models[tool],
                                                                                rebuilt)
                rows.append({'task': task, 'tool': tool, 'strategy': strategy, 'seed': seed,
                             'noise': noise, 'success': success, 'rul_contacts': r_c,
                             'rul_wrench': r_w, 'dex': dex(r_c, r_w), 'flagged': flagged,
                             'point_mm': point_error_mm(contacts, rebuilt),
                             'error_contacts': e_c, 'error_wrench': e_w})
                print(json.dumps(rows[-1]), flush=True)
    for env in envs.values():
        env.close()
    table = summarise(rows)
    print(table)
    print('%d episodes, %.0f s' % (len(rows), time.perf_counter() - t0))
    if args.out:
        pathlib.Path(args.out).with_suffix('.jsonl').write_text(
            ''.join(json.dumps(r) + '\n' for r in rows))
        pathlib.Path(args.out).write_text(HEADER + table + '\n')
    return 0


HEADER = """# RUL from the wrist against RUL from the contacts

Generated by `scripts/studies/fea/wrist_validation.py` (the command is in its docstring); the
per-episode rows are in `wrist_loads.jsonl` beside this file. Each row group is one
strategy on one tool; each episode ran once, its loads both as the simulator's contacts
and as rebuilt from the flange's F/T readings at 500 Hz (`loads_from: wrench`).
|dex| = |log10 RUL(wrench) - log10 RUL(contacts)|; "flagged" is the share of samples with
a contact that no single contact explains (marked, given no load). Where the error with
noise comes from (force or point, white noise or offset, by the episode's life):
`wrist_noise_floor.md` beside this file.

"""


def summarise(rows):
    """Return the markdown table: per case, noise off and on."""
    out = ['| task | tool | strategy | episodes | median dex (off) | within 0.3 dex (off) | '
           'median dex (noise) | within 0.5 dex (noise) | flagged (noise) | '
           'point error mm (off / noise) |',
           '|---|---|---|---|---|---|---|---|---|---|']
    groups = {}
    for r in rows:
        groups.setdefault((r['task'], r['tool'], r['strategy']), []).append(r)
    totals = {'off': [], 'on': []}
    refused = [r for r in rows if math.isnan(r['dex'])]
    for (task, tool, strategy), rs in groups.items():
        rs = [r for r in rs if not math.isnan(r['dex'])]
        if not rs:
            continue
        off = [r['dex'] for r in rs if not r['noise']]
        on = [r['dex'] for r in rs if r['noise']]
        flagged = [r['flagged'] for r in rs if r['noise']]
        mm = [[r['point_mm'] for r in rs if r['noise'] == noise and not math.isnan(r['point_mm'])]
              for noise in (False, True)]
        mm = [float(np.median(v)) if v else math.nan for v in mm]
        totals['off'] += [(task, d) for d in off]
        totals['on'] += [(task, d) for d in on]
        out.append('| %s | %s | %s | %d | %.2f | %d/%d | %.2f | %d/%d | %.1f%% | %.1f / %.1f |'
                   % (task, tool, strategy, len(off), float(np.median(off)),
                      sum(d <= 0.3 for d in off), len(off), float(np.median(on)),
                      sum(d <= 0.5 for d in on), len(on), 100 * float(np.mean(flagged)),
                      mm[0], mm[1]))
    for task in ('object_moving', 'door_opening'):
        off = [d for t, d in totals['off'] if t == task]
        on = [d for t, d in totals['on'] if t == task]
        if off:
            out.append('| **%s, all** | | | %d | %.2f | **%.0f%%** | %.2f | **%.0f%%** | | |' % (
                task, len(off), float(np.median(off)), 100 * np.mean(np.array(off) <= 0.3),
                float(np.median(on)), 100 * np.mean(np.array(on) <= 0.5)))
    for r in refused:
        out.append('\nNot in the table: %s %s %s seed %d (noise %s): the FEA refused the %s '
                   'loads: %s' % (r['task'], r['tool'], r['strategy'], r['seed'], r['noise'],
                                  'contact' if r['error_contacts'] else 'rebuilt',
                                  r['error_contacts'] or r['error_wrench']))
    return '\n'.join(out)


if __name__ == '__main__':
    main()
