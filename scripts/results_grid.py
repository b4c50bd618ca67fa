"""
The first-results training grid: a queue of ``lifespan-train`` runs, one per core, resumable.

Each run goes to ``OUT/<task>_<tool>_<method>[_log]_s<seed>/`` (checkpoint.zip, episodes.csv,
train.log). A run already finished is skipped; an interrupted one is resumed from its last
checkpoint (``--resume``). Evaluate the finished runs with ``lifespan-evaluate``
(``scripts/results_report.py`` does all of them).

The grid, most important first (:func:`grid`): Object-Moving Tool1 and Tool2, ``ours`` and
``baseline``, 15,000 steps (about 900 episodes: the paper's E = 2,500 did not fit one
session of this machine), seeds 0-2; Door-Opening Tool1 at E = 2,500 (6 steps each); log
ARN on both tools; ``static`` and ``torque`` on Tool1.

Run: env/run.sh python scripts/results_grid.py --out out/grid --workers 2 [--only PATTERN]
"""

import argparse
from concurrent.futures import ThreadPoolExecutor
import fnmatch
import os
import pathlib
import shutil
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _run(task, tool, method, seed, budget, suffix='', extra=()):
    name = '%s_%s_%s%s_s%d' % (task, tool, method, suffix, seed)
    return name, ['--task', task, '--tool', tool, '--method', method,
                  '--seed', str(seed)] + list(budget) + list(extra)


OM = ['--timesteps', '15000']
DOOR = ['--timesteps', '20000', '--episodes', '2500']
#: runs that continue another run's checkpoint: name -> the run to copy
CONTINUE = {}


def grid():
    """Yield ``(name, lifespan-train arguments)`` for every run, most important first."""
    for seed in (0, 1):
        for tool in ('tool1', 'tool2'):
            for method in ('ours', 'baseline'):
                yield _run('object_moving', tool, method, seed, OM)
        if seed == 0:
            for method in ('ours', 'baseline'):
                yield _run('door_opening', 'tool1', method, 0, DOOR)
            for tool in ('tool1', 'tool2'):
                yield _run('object_moving', tool, 'ours', 0, OM, '_log', ['--arn-mode', 'log'])
    for tool in ('tool1', 'tool2'):
        for method in ('ours', 'baseline'):
            yield _run('object_moving', tool, method, 2, OM)
    yield _run('object_moving', 'tool1', 'static', 0, OM)
    yield _run('object_moving', 'tool1', 'torque', 0, OM)
    for seed in (1, 2):
        yield _run('object_moving', 'tool1', 'ours', seed, OM, '_log', ['--arn-mode', 'log'])
    for seed in (1, 2):
        for method in ('ours', 'baseline'):
            yield _run('door_opening', 'tool1', method, seed, DOOR)


def finished(folder: pathlib.Path) -> bool:
    """Return True if the run's log says it completed."""
    log = folder / 'train.log'
    return log.exists() and 'finished' in log.read_text()


def run_one(name, args, out: pathlib.Path) -> str:
    folder = out / name
    if finished(folder):
        return '%s: already finished' % name
    if name in CONTINUE and not (folder / 'checkpoint.zip').exists():
        source = out / CONTINUE[name]
        if not finished(source):
            return '%s: waits for %s' % (name, source.name)
        folder.mkdir(parents=True, exist_ok=True)
        for member in ('checkpoint.zip', 'episodes.csv'):
            shutil.copy2(source / member, folder / member)
    folder.mkdir(parents=True, exist_ok=True)
    cmd = [str(ROOT / 'env' / 'ros2-run'), 'lifespan_policy', 'lifespan-train',
           '--out', str(folder), '--resume', '--tensorboard'] + args
    t0 = time.time()
    with open(folder / 'train.log', 'a') as log:
        log.write('$ %s\n' % ' '.join(cmd))
        log.flush()
        rc = subprocess.call(cmd, stdout=log, stderr=log,
                             env=dict(os.environ, OMP_NUM_THREADS='1'))
        if rc == 0:
            log.write('finished in %.0f s\n' % (time.time() - t0))
    return '%s: rc %d in %.0f s' % (name, rc, time.time() - t0)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='out/grid')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--only', default='*', help='fnmatch pattern over run names')
    parser.add_argument('--list', action='store_true', help='print the runs and exit')
    args = parser.parse_args()
    runs = [(n, a) for n, a in grid() if fnmatch.fnmatch(n, args.only)]
    if args.list:
        for name, run_args in runs:
            print(name, ' '.join(run_args))
        return 0
    out = pathlib.Path(args.out)
    with ThreadPoolExecutor(max_workers=args.workers) as pool:
        for line in pool.map(lambda r: run_one(r[0], r[1], out), runs):
            print(line, flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
