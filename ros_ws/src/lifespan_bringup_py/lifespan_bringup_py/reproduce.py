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
evaluated again, and a killed run resumes from its last checkpoint (``--resume``).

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
import os
import pathlib
import subprocess
import sys
import tempfile
import time
from typing import Dict, List, Optional, Tuple

from lifespan_tools.atomic import atomic_write

OM_TOOLS = ('tool1', 'tool2', 'tool3', 'tool4')
OM_METHODS = ('ours', 'baseline', 'static', 'torque')
DOOR_TOOLS = ('tool1', 'tool2')
DOOR_METHODS = ('ours', 'baseline')
#: the paper's figures (Q1-Q4): improvement of ours over baseline in mean RUL
PAPER = {'object_moving': '1.33-8.01x across Tools 1-4',
         ('door_opening', 'tool1'): 4.61, ('door_opening', 'tool2'): 6.49}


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


def paper_grid(seeds: int = 3, om_timesteps: int = 15_000, door_timesteps: int = 20_000,
               door_episodes: int = 2_500, om_tools=OM_TOOLS, om_methods=OM_METHODS,
               door_tools=DOOR_TOOLS, door_methods=DOOR_METHODS) -> List[Run]:
    """Return the grid's runs, seed by seed (see the module docstring)."""
    if seeds < 1:
        raise ValueError('seeds must be >= 1, got %d' % seeds)
    om = ('--timesteps', str(om_timesteps))
    door = ('--timesteps', str(door_timesteps), '--episodes', str(door_episodes))
    runs = []
    for seed in range(seeds):
        runs += [Run('object_moving', t, m, seed, om) for t in om_tools for m in om_methods]
        runs += [Run('door_opening', t, m, seed, door) for t in door_tools
                 for m in door_methods]
    return runs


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
    try:
        if not finished(folder):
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
        eval_dir = folder.parent / 'eval'
        report = eval_dir / ('%s.json' % run.name)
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
        result['episodes'] = (folder / 'episodes.csv').read_text()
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
        if not (path.exists() and path.read_text() == text):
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


def _factor(table: Dict, task: str, tool: str, method: str, against: str = 'baseline'):
    entry = table.get('%s/%s' % (task, tool))
    if not entry:
        return None
    if against == 'baseline':
        imp = entry['improvement_vs_baseline'].get(method)
        return imp['rul_mean'] if imp else None
    m = entry['methods']
    a, b = m.get(method), m.get(against)
    if not a or not b or not a['rul_mean']['mean'] or not b['rul_mean']['mean']:
        return None
    return {'mean': a['rul_mean']['mean'] / b['rul_mean']['mean'], 'std': None,
            'n': min(a['rul_mean']['n'], b['rul_mean']['n'])}


def _x(f) -> str:
    if f is None or f['mean'] is None:
        return 'not run'
    if f.get('std') is None:
        return '%.3g× (ratio of the means, %d seeds)' % (f['mean'], f['n'])
    return '%.3g ± %.3g× (%d seeds)' % (f['mean'], f['std'], f['n'])


def paper_markdown(table: Dict) -> str:
    """Return ``paper.md``: each of the paper's figures beside ours."""
    lines = ['# Beside the paper', '',
             'Improvement factors are the mean RUL of a method over the mean RUL of '
             '`baseline` on the same seed, averaged over seeds (lifespan-report).', '',
             '## Q1: Object-Moving, ours against baseline (paper: %s)' % PAPER[
                 'object_moving'], '',
             '| tool | ours / baseline (mean RUL) | success ours | success baseline |',
             '|---|---|---|---|']

    def success(task, tool, method):
        m = table.get('%s/%s' % (task, tool), {}).get('methods', {}).get(method)
        return '%.2f' % m['success_rate']['mean'] if m else '–'
    for tool in OM_TOOLS:
        lines.append('| %s | %s | %s | %s |' % (
            tool, _x(_factor(table, 'object_moving', tool, 'ours')),
            success('object_moving', tool, 'ours'), success('object_moving', tool,
                                                            'baseline')))
    lines += ['', '## Q2: ARN against a static reward (paper: ARN higher and steadier on '
              'all four tools)', '', '| tool | ours / static (mean RUL) | success static |',
              '|---|---|---|']
    for tool in OM_TOOLS:
        lines.append('| %s | %s | %s |' % (tool, _x(_factor(table, 'object_moving', tool,
                                                            'ours', 'static')),
                                           success('object_moving', tool, 'static')))
    lines += ['', '## Q3: torque minimisation (paper: some gain on Tools 1, 3, 4; poor on '
              'Tool2, far below ours on Tool4)', '',
              '| tool | torque / baseline | ours / torque | success torque |', '|---|---|---|---|']
    for tool in OM_TOOLS:
        lines.append('| %s | %s | %s | %s |' % (
            tool, _x(_factor(table, 'object_moving', tool, 'torque')),
            _x(_factor(table, 'object_moving', tool, 'ours', 'torque')),
            success('object_moving', tool, 'torque')))
    lines += ['', '## Q4: Door-Opening, ours against baseline', '',
              '| tool | paper | here | success ours | success baseline |',
              '|---|---|---|---|---|']
    for tool in DOOR_TOOLS:
        lines.append('| %s | %.2f× | %s | %s | %s |' % (
            tool, PAPER[('door_opening', tool)], _x(_factor(table, 'door_opening', tool,
                                                            'ours')),
            success('door_opening', tool, 'ours'), success('door_opening', tool,
                                                           'baseline')))
    return '\n'.join(lines) + '\n'


def write_reports(out: pathlib.Path) -> pathlib.Path:
    """Write ``OUT/report`` (lifespan-report and paper.md); return paper.md's path."""
    from lifespan_policy.report import write_report
    table = write_report(out / 'eval', out, out / 'report')
    path = out / 'report' / 'paper.md'
    atomic_write(path, paper_markdown(table))
    return path


def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out/reproduce')
    parser.add_argument('--seeds', type=int, default=3)
    parser.add_argument('--timesteps', type=int, default=15_000,
                        help='Object-Moving steps per run')
    parser.add_argument('--door-timesteps', type=int, default=20_000)
    parser.add_argument('--door-episodes', type=int, default=2_500,
                        help="the paper's E (a run stops at whichever comes first)")
    parser.add_argument('--trials', type=int, default=100, help='evaluation trials per run')
    parser.add_argument('--only', default='*', help='fnmatch pattern over run names')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                        help='runs at once on the local pool (default: one per core)')
    parser.add_argument('--ray-address', default=None,
                        help="run on Ray: 'auto', HOST:PORT, or 'local' (a local instance)")
    parser.add_argument('--list', action='store_true', help='print the runs and exit')
    parser.add_argument('--report-only', action='store_true',
                        help='write the report from what is evaluated; train nothing')
    args = parser.parse_args(argv)
    if args.workers < 1 or args.trials < 1:
        parser.error('--workers and --trials must be >= 1')
    try:
        runs = [r for r in paper_grid(args.seeds, args.timesteps, args.door_timesteps,
                                      args.door_episodes) if fnmatch.fnmatch(r.name, args.only)]
    except ValueError as exc:
        parser.error(str(exc))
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
