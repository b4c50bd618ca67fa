"""
``lifespan-reproduce``: the paper's experiment grid, trained, evaluated and reported.

The grid (:func:`paper_grid`): Object-Moving with Tools 1-4 x ``ours`` / ``baseline`` /
``static`` (the paper's "Ours w/o ARN") / ``torque``, and Door-Opening with Tools 1-2 x
``ours`` / ``baseline``, each with ``--seeds`` seeds (3). Runs are ordered seed by seed, so
that a grid stopped half-way still has whole comparisons. Each run is ``lifespan-train``
(in-process: the graph path gives the same episodes, see tests/test_learner_graph.py)
then ``lifespan-evaluate`` (100 trials), in its own processes, with one torch thread.

Layout of OUT: ``OUT/<task>_<tool>_<method>_s<seed>/`` (checkpoint.zip, episodes.csv,
train.log), ``OUT/eval/<run>.json``, ``OUT/report/`` (``lifespan-report``'s tables and
plots, and ``paper.md``: each figure beside the paper's).

Resumable: a run whose log says it finished is not trained again, an evaluated one is not
evaluated again, and a killed run resumes from its last checkpoint (``--resume``). A run
whose evaluation is in ``OUT/eval`` is done, with or without its folder: a grid carried to
another machine as its ``eval/*.json`` and ``<run>/episodes.csv`` (the checkpoints left
behind) goes on with the runs it lacks.

Where it runs: a local pool of ``--workers`` runs at once (default: one per core), or, with
``--ray-address ADDRESS`` (``auto``, ``HOST:PORT``, or ``local`` to start a local
instance of ``--workers`` CPUs), an existing Ray cluster, each run one Ray task
(``num_cpus=1``, ``max_calls=1``: a fresh worker process per run, since Ray reuses workers
and does not limit CPU). The tasks return their evaluation and episode log, which are
written into OUT on this machine. Ray's workers need the project's environment (start
them with ``env/run.sh ray start ...``).
"""

import argparse
import concurrent.futures
import dataclasses
import fnmatch
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Tuple

from lifespan_policy.arn import MODES as ARN_MODES
from lifespan_policy.report import CONVERGED, converged
from lifespan_policy.runner import env_overrides
from lifespan_policy.train import TIME_LIMITS, TrainConfig
from lifespan_tools.atomic import atomic_write
from lifespan_tools.cli import command
import numpy as np

OM_TOOLS = ('tool1', 'tool2', 'tool3', 'tool4')
OM_METHODS = ('ours', 'baseline', 'static', 'torque')
DOOR_TOOLS = ('tool1', 'tool2')
DOOR_METHODS = ('ours', 'baseline')
#: the paper's minibatch B (its parameter table; TrainConfig's default)
PAPER_BATCH = TrainConfig.batch_size
#: SAC's step and Polyak factor of the grid (the paper gives none: SB3's defaults).
DEFAULT_LR, DEFAULT_TAU = TrainConfig.learning_rate, TrainConfig.tau
#: the methods whose life reward ARN normalises (TrainConfig.arn_mode applies to them)
ARN_METHODS = ('ours', 'torque')


def paper_factor(task: str, tool: str = '*'):
    """Return the paper's ours/baseline factor in mean RUL (Q1, Q4) from the task's spec."""
    from lifespan_sim.tasks import task_entry
    paper = task_entry(task).paper
    return paper[tool] if tool in paper else paper['*']


@dataclasses.dataclass(frozen=True)
class Run:
    """
    One training run of the grid and its ``lifespan-train`` arguments.

    :param budget: ``--timesteps`` / ``--episodes`` arguments.
    :param variant: a name suffix and the arguments that make it (``('log',
        ('--arn-mode', 'log'))``), for ablations outside the paper's grid.
    """

    task: str
    tool: str
    method: str
    seed: int
    budget: Tuple[str, ...]
    variant: Tuple[str, Tuple[str, ...]] = ('', ())

    @property
    def name(self) -> str:
        """Return the run's folder name."""
        suffix = '_' + self.variant[0] if self.variant[0] else ''
        return '%s_%s_%s%s_s%d' % (self.task, self.tool, self.method, suffix, self.seed)

    def train_args(self) -> List[str]:
        """Return the ``lifespan-train`` arguments (without ``--out``)."""
        return ['--task', self.task, '--tool', self.tool, '--method', self.method,
                '--seed', str(self.seed)] + list(self.budget) + list(self.variant[1])


def env_variant(overrides: Tuple[str, ...]) -> Tuple[str, Tuple[str, ...]]:
    """
    Return the :attr:`Run.variant` of ``lifespan-train --env`` overrides.

    ``('success_extra=6',)`` gives ``('success_extra6', ('--env', 'success_extra=6'))``,
    so that a run with a changed task never shares a folder with the paper's task.
    """
    name, args = [], []
    for item in overrides:
        field, sep, value = item.partition('=')
        if not sep or not field.strip() or not value.strip():
            raise ValueError('an env override is FIELD=VALUE, got %r' % item)
        name.append(field.strip() + ''.join(c for c in value.strip() if c.isalnum() or c == '.'))
        args += ['--env', '%s=%s' % (field.strip(), value.strip())]
    return '_'.join(name), tuple(args)


def extend_variant(variant: Tuple[str, Tuple[str, ...]], name: str,
                   args: Tuple[str, ...]) -> Tuple[str, Tuple[str, ...]]:
    """Return :attr:`Run.variant` ``variant`` with ``name`` and ``args`` added after it."""
    return '_'.join(n for n in (variant[0], name) if n), variant[1] + tuple(args)


def sac_variant(batch_size: int = PAPER_BATCH, learning_rate: float = DEFAULT_LR,
                tau: float = DEFAULT_TAU, time_limit: str = 'task',
                target_entropy: Optional[float] = None) -> Tuple[str, Tuple[str, ...]]:
    """
    Return the :attr:`Run.variant` of SAC settings that differ from the grid's defaults.

    ``sac_variant(256, 1e-4)`` gives ``('b256_lr0.0001', ('--batch-size', '256',
    '--learning-rate', '0.0001'))``; ``time_limit='terminal'`` adds ``tlterminal`` and
    ``--time-limit terminal``; ``target_entropy=-5.0`` adds ``te-5.0``; the defaults give
    ``('', ())``.
    """
    if time_limit not in TIME_LIMITS:
        raise ValueError('time_limit must be one of %s, got %r' % (tuple(TIME_LIMITS),
                                                                   time_limit))
    # Refused here as lifespan-train would refuse it, before any run starts.
    TrainConfig(batch_size=batch_size, learning_rate=learning_rate, tau=tau,
                target_entropy=target_entropy)
    names, args = [], []
    for tag, flag, value, default in (('b', '--batch-size', batch_size, PAPER_BATCH),
                                      ('lr', '--learning-rate', learning_rate, DEFAULT_LR),
                                      ('tau', '--tau', tau, DEFAULT_TAU)):
        if value != default:
            names.append('%s%s' % (tag, repr(value)))
            args += [flag, repr(value)]
    if target_entropy is not None:
        names.append('te%r' % float(target_entropy))
        args += ['--target-entropy', repr(float(target_entropy))]
    if time_limit != 'task':
        names.append('tl' + time_limit)
        args += ['--time-limit', time_limit]
    return '_'.join(names), tuple(args)


def paper_grid(seeds: int = 3, om_timesteps: int = 60_000, door_timesteps: int = 20_000,
               door_episodes: int = 2_500, om_tools=OM_TOOLS, om_methods=OM_METHODS,
               door_tools=DOOR_TOOLS, door_methods=DOOR_METHODS,
               door_env: Tuple[str, ...] = (), om_episodes: Optional[int] = 2_500,
               batch_size: int = PAPER_BATCH, learning_rate: float = DEFAULT_LR,
               tau: float = DEFAULT_TAU, om_time_limit: str = 'task',
               target_entropy: Optional[float] = None, arn_mode: str = 'linear',
               om_observe_time: bool = False) -> List[Run]:
    """
    Return the grid's runs, seed by seed (see the module docstring).

    :param door_env: ``lifespan-train --env`` overrides of the door task (e.g.
        ``success_extra=6``); the door runs' names then carry them (:func:`env_variant`).
    :param om_episodes: the Object-Moving episode budget (the paper's E; 0: the steps
        alone) beside the steps; a run stops at whichever comes first.
    :param batch_size: SAC's minibatch of every run; another than the paper's B = 32
        names the runs after it (``_b256``), so they never share a folder with the paper's.
    :param learning_rate: SAC's Adam step of every run; another than the default names
        the runs after it (``_lr0.0001``).
    :param tau: the target critics' Polyak factor; another than the default names the
        runs after it (``_tau0.001``).
    :param om_time_limit: how the Object-Moving runs' critic treats the time limit
        (``lifespan-train --time-limit``); another than ``task`` names them after it
        (``_tlbootstrap``: the grid before 2026-12-24, ``_tlterminal``: the task's rule
        since, named apart). The door runs keep theirs (terminal: bootstrapping it is
        what made SAC un-learn the door).
    :param target_entropy: SAC's entropy target of every run (None: -dim(action)); given,
        it names the runs after it (``_te-5.0``).
    :param arn_mode: the life reward's normalisation of the methods that have one
        (``ours``, ``torque``): ``linear`` (the paper) or ``log`` (``lifespan-train
        --arn-mode log``, those runs named ``_arnlog``; the others' runs are unchanged).
    :param om_observe_time: the Object-Moving runs see t / T (``lifespan-train
        --observe-time``; named ``_tobs``); the door runs are unchanged.
    """
    if seeds < 1:
        raise ValueError('seeds must be >= 1, got %d' % seeds)
    om = ('--timesteps', str(om_timesteps))
    if om_episodes:
        om += ('--episodes', str(om_episodes))
    door = ('--timesteps', str(door_timesteps), '--episodes', str(door_episodes))
    batch_variant = sac_variant(batch_size, learning_rate, tau, target_entropy=target_entropy)
    om_variant = sac_variant(batch_size, learning_rate, tau, om_time_limit, target_entropy)
    if om_observe_time:
        om_variant = extend_variant(om_variant, 'tobs', ('--observe-time',))
    door_variant = extend_variant(env_variant(tuple(door_env)), *batch_variant)
    if arn_mode not in ARN_MODES:
        raise ValueError('arn_mode must be one of %s, got %r' % (ARN_MODES, arn_mode))

    def variant(base: Tuple[str, Tuple[str, ...]], method: str) -> Tuple[str, Tuple[str, ...]]:
        if arn_mode == 'linear' or method not in ARN_METHODS:
            return base
        return extend_variant(base, 'arn' + arn_mode, ('--arn-mode', arn_mode))

    runs = []
    for seed in range(seeds):
        runs += [Run('object_moving', t, m, seed, om, variant(om_variant, m)) for t in om_tools
                 for m in om_methods]
        runs += [Run('door_opening', t, m, seed, door, variant(door_variant, m))
                 for t in door_tools for m in door_methods]
    return runs


def grid_methods(text: str) -> Dict[str, Tuple[str, ...]]:
    """
    Return ``paper_grid``'s ``om_methods`` and ``door_methods`` from ``--methods M1,M2``.

    Both tasks get the methods given; a method outside ``train.METHODS`` or given twice is
    a ValueError.
    """
    from lifespan_policy.train import METHODS
    methods = tuple(m.strip() for m in text.split(',') if m.strip())
    unknown = [m for m in methods if m not in METHODS]
    if not methods or unknown or len(set(methods)) != len(methods):
        raise ValueError('--methods takes distinct methods among %s, got %r'
                         % (', '.join(METHODS), text))
    return {'om_methods': methods, 'door_methods': methods}


def finished(folder: pathlib.Path) -> bool:
    """Return True if the run's log says its training completed."""
    log = folder / 'train.log'
    return log.exists() and 'finished' in log.read_text()


def _python_module(module: str) -> List[str]:
    return [sys.executable, '-m', module]


def run_one(run: Run, out: str, trials: int, eval_seed: int = 10_000) -> Dict:
    """
    Train (or resume) and evaluate one run; return its outcome and files' text.

    Works in ``OUT/<run>`` when OUT is writable here (this machine, or a shared folder),
    else in a temporary folder (a Ray node without OUT). Returns ``{'name', 'status',
    'seconds', 'eval', 'episodes'}``; ``eval`` and ``episodes`` are the texts of the
    evaluation JSON and the episode log (None if the run failed).
    """
    t0 = time.time()
    try:
        folder = pathlib.Path(out) / run.name
        folder.mkdir(parents=True, exist_ok=True)
        scratch = None
    except OSError:
        scratch = tempfile.TemporaryDirectory(prefix='lifespan-run-')
        folder = pathlib.Path(scratch.name) / run.name
        folder.mkdir(parents=True)
    env = dict(os.environ, OMP_NUM_THREADS='1', MKL_NUM_THREADS='1')
    result = {'name': run.name, 'status': '', 'seconds': 0.0, 'eval': None, 'episodes': None}
    eval_dir = folder.parent / 'eval'
    report = eval_dir / ('%s.json' % run.name)
    try:
        if not finished(folder) and not report.exists():
            cmd = _python_module('lifespan_policy.runner') + [
                '--out', str(folder), '--resume'] + run.train_args()
            with open(folder / 'train.log', 'a') as log:
                log.write('$ %s\n' % ' '.join(cmd))
                log.flush()
                rc = subprocess.call(cmd, stdout=log, stderr=log, env=env)
                if rc != 0:
                    result['status'] = 'training failed (exit %d), see %s' % (
                        rc, folder / 'train.log')
                    return result
                log.write('finished in %.0f s\n' % (time.time() - t0))
        if not report.exists():
            cmd = _python_module('lifespan_policy.evaluate') + [
                str(folder), '--trials', str(trials), '--seed', str(eval_seed),
                '--out', str(eval_dir)]
            with open(folder / 'evaluate.log', 'w') as log:
                rc = subprocess.call(cmd, stdout=log, stderr=log, env=env)
            if rc != 0:
                result['status'] = 'evaluation failed (exit %d), see %s' % (
                    rc, folder / 'evaluate.log')
                return result
        result['eval'] = report.read_text()
        episodes = folder / 'episodes.csv'
        result['episodes'] = episodes.read_text() if episodes.exists() else None
        result['status'] = 'done'
        return result
    finally:
        result['seconds'] = time.time() - t0
        if scratch is not None:
            scratch.cleanup()


def gather(result: Dict, out: pathlib.Path) -> None:
    """Write a run's returned evaluation and episode log into OUT (if not already there)."""
    if result['eval'] is None:
        return
    for path, text in ((out / 'eval' / ('%s.json' % result['name']), result['eval']),
                       (out / result['name'] / 'episodes.csv', result['episodes'])):
        if text is not None and not (path.exists() and path.read_text() == text):
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, text)


def run_local(runs: List[Run], out: pathlib.Path, workers: int, trials: int, log=print):
    """Run the grid on a local pool, ``workers`` runs at once; return the results."""
    results = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        # Threads only wait: each run is its own processes (train, then evaluate).
        futures = {pool.submit(run_one, r, str(out), trials): r for r in runs}
        for future in concurrent.futures.as_completed(futures):
            results.append(future.result())
            gather(results[-1], out)
            _progress(log, results[-1], len(results), len(runs))
    return results


def run_ray(runs: List[Run], out: pathlib.Path, trials: int, address: Optional[str] = None,
            num_cpus: Optional[int] = None, log=print):
    """
    Run the grid as Ray tasks; return the results.

    Uses the Ray instance already initialised in this process if there is one, else
    connects to ``address`` (``local``: starts one of ``num_cpus`` CPUs).
    """
    import ray
    if not ray.is_initialized():
        if address == 'local':
            ray.init(num_cpus=num_cpus, include_dashboard=False)
        else:
            ray.init(address=address)
    task = ray.remote(num_cpus=1, max_calls=1)(run_one)
    pending = {task.remote(r, str(out), trials): r for r in runs}
    results = []
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        for ref in done:
            pending.pop(ref)
            results.append(ray.get(ref))
            gather(results[-1], out)
            _progress(log, results[-1], len(results), len(runs))
    return results


def _progress(log, result: Dict, n: int, total: int) -> None:
    log('[%d/%d] %s: %s (%.0f s)' % (n, total, result['name'], result['status'],
                                     result['seconds']))


def summaries(eval_dir: pathlib.Path) -> Dict:
    """Return ``{(task, tool, method): {seed: summary}}`` of the evaluation files."""
    from lifespan_policy.report import label
    out: Dict = {}
    for path in sorted(pathlib.Path(eval_dir).glob('*.json')):
        report = json.loads(path.read_text())
        if 'summary' not in report or 'config' not in report:
            continue
        c = report['config']
        summary = dict(report['summary'])
        ok = [t['rul'] for t in report.get('trials', ())
              if t['success'] and t['rul'] is not None and np.isfinite(t['rul'])]
        summary['rul_mean_success'] = float(np.mean(ok)) if ok else None
        out.setdefault((c['task'], c['tool'], label(c)), {})[c['seed']] = summary
    return out


def paired_factor(runs: Dict, task: str, tool: str, method: str,
                  against: str = 'baseline', key: str = 'rul_mean', life: bool = False) -> Dict:
    """
    Return the mean-RUL factor of ``method`` over ``against``, paired by seed.

    ``{'factors': [one per common seed], 'why': '', 'skipped': n}``; ``why`` says why
    there is none (not run, or a mean RUL <= 0: the tool broke in its first execution).
    With ``key='rul_mean_success'`` a seed where either has no successful trial is
    skipped and counted. With ``life``, the factor of the mean life 1/D = RUL + 1 (the
    executions a new tool lasts, this one included), which stays defined where a tool
    breaks in its first execution (1/D < 1).
    """
    a, b = runs.get((task, tool, method), {}), runs.get((task, tool, against), {})
    seeds = sorted(set(a) & set(b))
    if not seeds:
        return {'factors': [], 'why': 'not run', 'skipped': 0}
    if not any(key in a[seed] and key in b[seed] for seed in seeds):
        return {'factors': [], 'why': 'not in these evaluation files (older than %s)' % key,
                'skipped': 0}
    factors, skipped = [], 0
    for seed in seeds:
        x, y = a[seed].get(key), b[seed].get(key)
        if x is None or y is None:
            skipped += 1
            continue
        if life:
            x, y = x + 1.0, y + 1.0
        if x <= 0 or y <= 0:
            return {'factors': [], 'why': 'undefined: a mean RUL <= 0 (the tool broke in '
                                          'its first execution)', 'skipped': skipped}
        factors.append(x / y)
    why = '' if factors else 'undefined: no seed where both succeeded'
    return {'factors': factors, 'why': why, 'skipped': skipped}


def comparable_factor(runs: Dict, task: str, tool: str, method: str,
                      against: str = 'baseline') -> Dict:
    """
    Split the paired factors by the convergence rule (:data:`CONVERGED`).

    ``{'comparable': [(seed, factor)], 'apart': [(seed, factor or None, success of
    method, success of against)], 'why': ''}``.
    """
    a, b = runs.get((task, tool, method), {}), runs.get((task, tool, against), {})
    seeds = sorted(set(a) & set(b))
    out = {'comparable': [], 'apart': [], 'why': '' if seeds else 'not run'}
    for seed in seeds:
        x, y = a[seed]['rul_mean'], b[seed]['rul_mean']
        factor = x / y if x is not None and y is not None and x > 0 and y > 0 else None
        sa, sb = a[seed]['success_rate'], b[seed]['success_rate']
        if factor is not None and converged(sa, sb):
            out['comparable'].append((seed, factor))
        else:
            out['apart'].append((seed, factor, sa, sb))
    return out


def _geomean(values) -> float:
    """Return the geometric mean of positive factors (they spread over decades)."""
    return float(np.exp(np.mean(np.log(values))))


def _comparable(f: Dict) -> str:
    v = [x for _, x in f['comparable']]
    if not v:
        if f['why']:
            return f['why']
        if any(converged(sa, sb) for _, _, sa, sb in f['apart']):
            return 'none defined (where both reach %.0f%%, a mean RUL <= 0)' % (
                100 * CONVERGED)
        return 'none (no seed where both reach %.0f%%)' % (100 * CONVERGED)
    return '%.3g× geometric mean (%s; %d seed(s))' % (
        _geomean(v), ', '.join('s%d %.3g' % (s, x) for s, x in f['comparable']), len(v))


def _apart(f: Dict) -> str:
    if not f['apart']:
        return '–'
    return '; '.join('s%d %s (success %.2f / %.2f)' % (
        s, '%.3g×' % x if x is not None else 'undefined', sa, sb)
        for s, x, sa, sb in f['apart'])


def _ruled(f: Dict) -> str:
    """Return the comparable factor, then the seeds set apart (one table cell)."""
    if f['why'] or not f['apart']:
        return _comparable(f)
    return '%s; apart: %s' % (_comparable(f), _apart(f))


def _x(f: Dict) -> str:
    v = f['factors']
    if not v:
        return f['why']
    skipped = '; %d seed(s) without a success left out' % f['skipped'] if f['skipped'] else ''
    if len(v) == 1:
        return '%.3g× (1 seed%s)' % (v[0], skipped)
    # The geometric mean, as in the comparable column: an arithmetic mean is the largest seed's.
    return '%.3g× geometric mean (%s; %d seeds%s)' % (
        _geomean(v), ', '.join('%.3g' % x for x in v), len(v), skipped)


def _success(runs: Dict, task: str, tool: str, method: str) -> str:
    seeds = runs.get((task, tool, method))
    if not seeds:
        return '–'
    return '%.2f' % float(np.mean([s['success_rate'] for s in seeds.values()]))


def _q1_rows(runs: Dict, method: str) -> List[str]:
    """Return Q1's table rows of ``method`` against the baseline, one per tool."""
    om, rows = 'object_moving', []
    for tool in OM_TOOLS:
        split = comparable_factor(runs, om, tool, method)
        rows.append('| %s | %s | %s | %s | %s | %s | %s |' % (
            tool, _comparable(split), _apart(split),
            _x(paired_factor(runs, om, tool, method)),
            _x(paired_factor(runs, om, tool, method, key='rul_mean_success')),
            _success(runs, om, tool, method), _success(runs, om, tool, 'baseline')))
    return rows


#: the both-metrics table's factor columns: (method, against, summary key)
LIFE_COLUMNS = (('ours', 'baseline', 'rul_mean'), ('ours', 'baseline', 'life_executions'))
DAMAGE_COLUMNS = (('ours_damage', 'baseline', 'rul_mean'),
                  ('ours_damage', 'baseline', 'life_executions'),
                  ('ours_damage', 'ours', 'life_executions'))


def _life_rows(runs: Dict, task: str, tools, damage: bool) -> List[str]:
    """
    Return the rows of the table on both metrics: the factors by mean RUL and by L.

    L (``life_executions``): the executions a tool lasts when the evaluation's trials are
    repeated in turn (lifespan_policy.tool_life). With ``damage``, ``ours_damage``'s
    columns and its success follow.
    """
    columns = LIFE_COLUMNS + (DAMAGE_COLUMNS if damage else ())
    rows = []
    for tool in tools:
        cells = [tool] + [_x(paired_factor(runs, task, tool, method, against, key=key))
                          for method, against, key in columns]
        if damage:
            cells.append(_success(runs, task, tool, 'ours_damage'))
        rows.append('| %s |' % ' | '.join(cells))
    return rows


def life_markdown(runs: Dict) -> List[str]:
    """Return paper.md's section on both metrics, mean RUL and the tool's life L."""
    lines = ['', "## Both metrics: the paper's mean RUL and the tool's life L", '',
             'L: the executions a tool lasts when the 100 evaluation trials are repeated in '
             'turn, 1 / max over elements of the mean damage (failed trials included). The '
             "paper's factors are by the mean RUL; L is what predicts a tool's life. "
             'Geometric means over the seeds both methods have, all seeds.']
    for task, tools in (('object_moving', OM_TOOLS), ('door_opening', DOOR_TOOLS)):
        if not any(key[0] == task for key in runs):
            continue
        damage = any(key[0] == task and key[2] == 'ours_damage' for key in runs)
        head = ['tool', 'ours / baseline, mean RUL', 'ours / baseline, L']
        if damage:
            head += ['ours_damage / baseline, mean RUL', 'ours_damage / baseline, L',
                     'ours_damage / ours, L', 'success ours_damage']
        lines += ['', '### %s' % task, '', '| %s |' % ' | '.join(head),
                  '|%s' % ('---|' * len(head))] + _life_rows(runs, task, tools, damage)
    return lines


def paper_markdown(runs: Dict) -> str:
    """Return ``paper.md``: each of the paper's figures beside ours (:func:`summaries`)."""
    om = 'object_moving'
    lines = ['# Beside the paper', '',
             'Factors: the mean RUL of a method over the mean RUL of the other on the same '
             'seed (100 evaluation trials each), the geometric mean over the seeds both '
             'have; the per-seed factors in brackets. Success rates: mean over seeds. A factor is '
             '*comparable* only on a seed where both methods reach %.0f%% success; the '
             'other seeds are shown apart with their success (ours / the other), since '
             'there the factor measures which method converged.' % (100 * CONVERGED), '',
             '## Q1: Object-Moving, ours against baseline (paper: %s)' % paper_factor(om), '',
             '| tool | comparable | not comparable | all seeds | the same, successful '
             'trials only | success ours | success baseline |',
             '|---|---|---|---|---|---|---|']
    lines += _q1_rows(runs, 'ours')
    if any(key[0] == om and key[2] == 'ours_log' for key in runs):
        lines += ['', '## Q1 with the log normalisation (outside the paper: `--arn-mode log`)',
                  '', '| tool | comparable | not comparable | all seeds | the same, '
                  'successful trials only | success ours_log | success baseline |',
                  '|---|---|---|---|---|---|---|'] + _q1_rows(runs, 'ours_log')
    lines += ['', '## Q2: ARN against a static reward (paper: ARN higher and steadier on '
              'all four tools)', '', '| tool | ours / static | success static |',
              '|---|---|---|']
    for tool in OM_TOOLS:
        lines.append('| %s | %s | %s |' % (
            tool, _ruled(comparable_factor(runs, om, tool, 'ours', 'static')),
            _success(runs, om, tool, 'static')))
    lines += ['', '## Q3: torque minimisation (paper: some gain on Tools 1, 3, 4; poor on '
              'Tool2, far below ours on Tool4)', '',
              '| tool | torque / baseline | ours / torque | success torque |',
              '|---|---|---|---|']
    for tool in OM_TOOLS:
        lines.append('| %s | %s | %s | %s |' % (
            tool, _ruled(comparable_factor(runs, om, tool, 'torque')),
            _ruled(comparable_factor(runs, om, tool, 'ours', 'torque')),
            _success(runs, om, tool, 'torque')))
    lines += ['', '## Q4: Door-Opening, ours against baseline', '',
              'Life: the factor of the mean of 1/D = RUL + 1 (executions a new tool lasts), '
              'defined where a tool breaks in its first execution.', '',
              '| tool | paper | comparable | not comparable | all seeds | all seeds, by life | '
              'success ours | success baseline |', '|---|---|---|---|---|---|---|---|']
    for tool in DOOR_TOOLS:
        split = comparable_factor(runs, 'door_opening', tool, 'ours')
        lines.append('| %s | %.2f× | %s | %s | %s | %s | %s | %s |' % (
            tool, paper_factor('door_opening', tool), _comparable(split), _apart(split),
            _x(paired_factor(runs, 'door_opening', tool, 'ours')),
            _x(paired_factor(runs, 'door_opening', tool, 'ours', life=True)),
            _success(runs, 'door_opening', tool, 'ours'),
            _success(runs, 'door_opening', tool, 'baseline')))
    lines += life_markdown(runs)
    return '\n'.join(lines) + '\n'


def write_reports(out: pathlib.Path) -> pathlib.Path:
    """Write ``OUT/report`` (lifespan-report and paper.md); return paper.md's path."""
    from lifespan_policy.report import write_report
    write_report(out / 'eval', out, out / 'report')
    path = out / 'report' / 'paper.md'
    atomic_write(path, paper_markdown(summaries(out / 'eval')))
    return path


def build_parser() -> argparse.ArgumentParser:
    """Return the command line's parser (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out/reproduce')
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--timesteps', type=int, default=60_000,
                        help='Object-Moving steps per run (a cap beside --episodes)')
    parser.add_argument('--door-timesteps', type=int, default=20_000)
    parser.add_argument('--door-episodes', type=int, default=2_500,
                        help="the paper's E (a run stops at whichever comes first)")
    parser.add_argument('--episodes', type=int, default=2_500,
                        help="the Object-Moving episode budget (the paper's E; 0: the steps "
                             'alone)')
    parser.add_argument('--door-env', action='append', default=[], metavar='FIELD=VALUE',
                        help='a door task override for lifespan-train --env (repeatable), '
                             'e.g. success_extra=6; the runs are named after it')
    parser.add_argument('--batch-size', type=int, default=PAPER_BATCH,
                        help="SAC's minibatch of every run (the paper's B = 32; another "
                             'names the runs after it, e.g. _b256)')
    parser.add_argument('--learning-rate', type=float, default=DEFAULT_LR,
                        help="SAC's Adam step of every run (another names the runs after it)")
    parser.add_argument('--tau', type=float, default=DEFAULT_TAU,
                        help="the target critics' Polyak factor of every run (likewise)")
    parser.add_argument('--target-entropy', type=float, default=None,
                        help="SAC's entropy target of every run (default -dim(action); "
                             'another names the runs after it, e.g. _te-5.0)')
    parser.add_argument('--om-time-limit', choices=tuple(TIME_LIMITS), default='task',
                        help='the Object-Moving critic at the time limit (lifespan-train '
                             '--time-limit; another than the task rule names the runs '
                             'after it, e.g. _tlterminal)')
    parser.add_argument('--arn-mode', choices=ARN_MODES, default='linear',
                        help="the life reward's normalisation of ours and torque (the "
                             "paper's linear; log names those runs _arnlog)")
    parser.add_argument('--om-observe-time', action='store_true',
                        help='the Object-Moving runs see t / T (lifespan-train '
                             '--observe-time, outside the paper; named _tobs)')
    parser.add_argument('--methods', default=None, metavar='M1,M2,...',
                        help="the methods of both tasks' runs, in place of the paper's "
                             '(Object-Moving: %s; the door: %s), e.g. '
                             'ours,baseline,ours_damage' % (','.join(OM_METHODS),
                                                            ','.join(DOOR_METHODS)))
    parser.add_argument('--trials', type=int, default=100, help='evaluation trials per run')
    parser.add_argument('--only', default='*', help='fnmatch pattern over run names')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='runs at once on the local pool (default: one per core)')
    parser.add_argument('--ray-address', default=None,
                        help="run on Ray: 'auto', HOST:PORT, or 'local' (a local instance)")
    parser.add_argument('--list', action='store_true', help='print the runs and exit')
    parser.add_argument('--report-only', action='store_true',
                        help='write the report from what is evaluated; train nothing')
    return parser


@command('lifespan-reproduce')
def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.workers < 1 or args.trials < 1:
        parser.error('--workers and --trials must be >= 1')
    try:
        methods = {} if args.methods is None else grid_methods(args.methods)
        runs = [r for r in paper_grid(args.seeds, args.timesteps, args.door_timesteps,
                                      args.door_episodes, door_env=tuple(args.door_env),
                                      **methods,
                                      om_episodes=args.episodes, batch_size=args.batch_size,
                                      learning_rate=args.learning_rate, tau=args.tau,
                                      om_time_limit=args.om_time_limit,
                                      target_entropy=args.target_entropy,
                                      arn_mode=args.arn_mode,
                                      om_observe_time=args.om_observe_time)
                if fnmatch.fnmatch(r.name, args.only)]
        # The door overrides are fields of the door's config (checked before any run).
        TrainConfig(task='door_opening', tool='tool1',
                    env_overrides=env_overrides(args.door_env))
    except ValueError as exc:
        parser.error(str(exc))
    if not runs and not args.report_only:
        parser.error('no run matches --only %r (see --list)' % args.only)
    if args.list:
        for r in runs:
            print(r.name, ' '.join(r.train_args()))
        return 0
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        if not runs:
            print('lifespan-reproduce: no run matches %r' % args.only, file=sys.stderr)
            return 2
        print('lifespan-reproduce: %d runs into %s (%s)' % (
            len(runs), out, 'Ray %s' % args.ray_address if args.ray_address else
            'local pool of %d' % args.workers), flush=True)
        if args.ray_address:
            results = run_ray(runs, out, args.trials, args.ray_address, args.workers)
        else:
            results = run_local(runs, out, args.workers, args.trials)
        failed = [r for r in results if r['status'] != 'done']
    else:
        failed = []
    try:
        path = write_reports(out)
    except ValueError as exc:
        print('lifespan-reproduce: %s' % exc, file=sys.stderr)
        return 1
    print(path.read_text())
    print('lifespan-reproduce: report in %s' % path.parent)
    for r in failed:
        print('lifespan-reproduce: %s: %s' % (r['name'], r['status']), file=sys.stderr)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
