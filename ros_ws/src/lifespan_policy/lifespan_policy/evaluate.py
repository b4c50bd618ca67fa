"""
Evaluation by the paper's protocol: N trials, randomized starts, deterministic policy.

The trials' initial object positions and environment parameters are randomized.
:func:`run_episodes` runs a policy on a wrapped env (in-process or the graph adapter) and
gives one row per trial: success, RUL, the task measure (object-goal distance or door
angle), steps and return, the peak flange force and whether the safety envelope stopped
it. :func:`summarize` turns rows into figures: the success rate, RUL mean ± std, median
and geometric mean (RULs are heavy-tailed), the trials whose RUL was refused or that
broke the tool in one execution (RUL <= 0), the task measure, the median and largest peak
flange force, the share of trials whose peak exceeds the robot's force limit
(``max_tcp_force_n`` of the shipped envelope), and the trials the envelope stopped.

``lifespan-evaluate RUN_DIR [RUN_DIR ...]`` evaluates trained runs (``checkpoint.zip``)
in-process with the FEA's default pipeline, and writes ``<out>/<run>.json`` with the
summary, the rows and the mean element damage over the trials (the heat-map of
:mod:`lifespan_policy.report`). The summary also gives the tool's life under repeated
use, L = 1 / max_i mean_e D_ie executions over every trial, with a bootstrap 90% interval
(:mod:`lifespan_policy.tool_life`).
"""

import argparse
import json
import math
import pathlib
import sys
from typing import Callable, Dict, List, Optional

from lifespan_fea.damage import RUL_CAP
from lifespan_policy.tool_life import repeated_use_life
from lifespan_tools.atomic import atomic_write
from lifespan_tools.cli import command
import numpy as np

#: rul_of(history) -> (RUL, element damage or None); raises ValueError if refused.
RulOf = Callable[[object], tuple]


def run_episodes(policy: Callable, env, trials: int, seed: int,
                 rul_of: Optional[RulOf] = None) -> List[Dict]:
    """
    Run ``trials`` episodes of ``policy(obs) -> action``; return one row per trial.

    :param env: a :class:`~lifespan_policy.wrappers.LifespanInfo`-wrapped env; its episode
        seeds come from ``seed``, so the same seed gives the same trials on every path.
    :param rul_of: the RUL of an episode's history; None: the wrapper's ``info['rul']``.
    """
    if trials < 1:
        raise ValueError('trials must be >= 1, got %d' % trials)
    rows = []
    for i in range(trials):
        obs, info = env.reset(seed=seed if i == 0 else None)
        row = {'trial': i, 'episode_seed': int(info['episode_seed']), 'steps': 0,
               'return': 0.0, 'peak_force_n': 0.0}
        done = False
        while not done:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            row['steps'] += 1
            row['return'] += float(reward)
            row['peak_force_n'] = max(row['peak_force_n'], float(info.get(
                'peak_force_n', getattr(env.unwrapped, 'last_peak_force_n', 0.0))))
            done = terminated or truncated
        row['envelope_stop'] = str(info.get('envelope_stop', ''))
        row['success'] = bool(info.get('task_success', False))
        row['task_measure'] = float(info.get('task_measure', math.nan))
        row['damage'] = None
        if rul_of is None:
            row['rul'] = float(info.get('rul', math.nan))
            row['rul_error'] = info.get('rul_error', info.get('bad_data', ''))
        else:
            try:
                row['rul'], row['damage'] = rul_of(env.unwrapped.load_history())
                row['rul_error'] = ''
            except ValueError as exc:
                row['rul'], row['rul_error'] = math.nan, str(exc)
        rows.append(row)
    return rows


def force_limit_n() -> float:
    """Return the robot's force limit: ``max_tcp_force_n`` of the shipped envelope file."""
    from lifespan_sim.hardware.envelope import SafetyEnvelope, shipped_envelope
    return float(SafetyEnvelope.from_yaml(shipped_envelope()).max_tcp_force_n)


def summarize(rows: List[Dict]) -> Dict:
    """Return the figures of a list of trial rows (see the module docstring)."""
    rul = np.array([r['rul'] for r in rows], dtype=float)
    peaks = np.array([r.get('peak_force_n', math.nan) for r in rows], dtype=float)
    peaks = peaks[np.isfinite(peaks)]
    limit = force_limit_n()
    finite = rul[np.isfinite(rul)]
    alive = finite[finite > 0]
    measure = np.array([r['task_measure'] for r in rows], dtype=float)
    measure = measure[np.isfinite(measure)]

    def stat(fn, values):
        return float(fn(values)) if len(values) else None
    return {
        'trials': len(rows),
        'success_rate': float(np.mean([r['success'] for r in rows])),
        'rul_mean': stat(np.mean, finite), 'rul_std': stat(np.std, finite),
        'rul_median': stat(np.median, finite),
        'rul_geomean': float(np.exp(np.mean(np.log(alive)))) if len(alive) else None,
        'rul_refused': int(np.sum(~np.isfinite(rul))),
        'broke_in_one_execution': int(np.sum(finite <= 0)),
        'task_measure_mean': stat(np.mean, measure),
        'task_measure_std': stat(np.std, measure),
        'peak_force_median_n': stat(np.median, peaks),
        'peak_force_max_n': stat(np.max, peaks),
        'force_limit_n': limit,
        'over_force_limit_share': float(np.mean(peaks > limit)) if len(peaks) else None,
        'envelope_stops': int(sum(bool(r.get('envelope_stop')) for r in rows)),
    }


def fea_rul_of(model, cap: float = RUL_CAP) -> RulOf:
    """Return rul_of(history) with the FEA's default pipeline and the full damage map."""
    from lifespan_fea.rul import estimate_rul

    def rul_of(history):
        result = estimate_rul(model, history, full_map=True)
        return float(min(result.rul, cap)), result.element_damage
    return rul_of


def evaluate_run(run_dir, trials: int = 100, seed: int = 10_000, model=None,
                 fea_model: Optional[str] = None) -> Dict:
    """
    Evaluate a trained run folder in-process; return its report dict.

    :param fea_model: the FEA model of the RULs (default: the one the run trained with);
        the report's ``fea_model`` says which.
    """
    from lifespan_policy import checkpoint
    from lifespan_policy.train import make_env, tool_model, TrainConfig
    run_dir = pathlib.Path(run_dir)
    sac, state = checkpoint.load_policy(run_dir / 'checkpoint.zip')
    if not state.get('config'):
        raise checkpoint.CheckpointError('%s has no run config (written by an older '
                                         'version)' % run_dir)
    config = TrainConfig(**state['config'])
    fea_model = fea_model or config.fea_model
    if model is None:
        model = tool_model(config.tool, fea_model)
    env = make_env(config)
    try:
        rows = run_episodes(lambda obs: sac.predict(obs, deterministic=True)[0], env,
                            trials, seed, fea_rul_of(model, config.rul_cap))
    finally:
        env.close()
    damage = [r.pop('damage') for r in rows]
    summary = summarize(rows)
    summary.update(repeated_use_life(damage, seed=seed))
    damage = [d for d in damage if d is not None and np.all(np.isfinite(d))]
    return {'run': run_dir.name, 'config': state['config'],
            'trained_timesteps': state['num_timesteps'], 'trained_episodes': len(state['rows']),
            'eval_seed': seed, 'fea_model': fea_model, 'summary': summary,
            'trials': rows,
            'mean_element_damage': np.mean(damage, axis=0).tolist() if damage else None}


def _g(value) -> str:
    return '-' if value is None else '%.3g' % value


@command('lifespan-evaluate')
def main(argv=None) -> int:
    """Command-line entry (``lifespan-evaluate``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('runs', nargs='+', help='run folders (with checkpoint.zip)')
    parser.add_argument('--trials', type=int, default=100)
    parser.add_argument('--seed', type=int, default=10_000, help='seed of the trials')
    parser.add_argument('--out', required=True, help='folder for <run>.json')
    parser.add_argument('--fea-model', choices=('plane_stress', 'plate'), default=None,
                        help="the FEA model of the RULs (default: the run's own)")
    args = parser.parse_args(argv)
    import torch
    torch.set_num_threads(1)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from lifespan_policy.checkpoint import CheckpointError
    for run in args.runs:
        try:
            report = evaluate_run(run, args.trials, args.seed, fea_model=args.fea_model)
        except (CheckpointError, OSError, ValueError) as exc:
            print('lifespan-evaluate: %s: %s' % (run, exc), file=sys.stderr)
            return 2
        atomic_write(out / (report['run'] + '.json'), json.dumps(report, indent=1))
        s = report['summary']
        print('%s: success %.2f, RUL mean %.3g median %.3g geomean %s, refused %d; '
              'life L %s executions (90%%: %s-%s)' % (
                  report['run'], s['success_rate'], s['rul_mean'] or math.nan,
                  s['rul_median'] or math.nan, '%.3g' % s['rul_geomean'] if s['rul_geomean']
                  else '-', s['rul_refused'], _g(s['life_executions']), _g(s['life_low']),
                  _g(s['life_high'])), flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
