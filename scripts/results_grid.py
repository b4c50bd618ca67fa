"""
The first-results training grid: a queue of ``lifespan-train`` runs, one per core, resumable.

Each run goes to ``OUT/<task>_<tool>_<method>[_log]_s<seed>/`` (checkpoint.zip, episodes.csv,
train.log). A run already finished is skipped; an interrupted one is resumed from its last
checkpoint (``--resume``). Evaluate the finished runs with ``lifespan-evaluate``
(``scripts/results_report.py`` does all of them).

The grid (issue 10, item 11):

- Object-Moving, Tool1 and Tool2: ``ours`` and ``baseline``, seeds 0-2, 15,000 steps
  (about 900 episodes: the paper's E = 2,500 does not fit this session's machine);
- Door-Opening, Tool1: ``ours`` and ``baseline``, seeds 0-2, E = 2,500 episodes (6 steps
  each: 15,000 steps);
- Object-Moving Tool1: ``ours`` with log ARN, ``static`` and ``torque``, seeds 0-2.

Run: env/run.sh python scripts/results_grid.py --out out/grid --workers 2 [--only PATTERN]
"""

import argparse
from concurrent.futures import ThreadPoolExecutor
import fnmatch
import os
import pathlib
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def grid():
    """Yield ``(name, lifespan-train arguments)`` for every run, most important first."""
    seeds = (0, 1, 2)
    for seed in seeds:
        for task, tool, budget in (('object_moving', 'tool1', ['--timesteps', '15000']),
                                   ('object_moving', 'tool2', ['--timesteps', '15000']),
                                   ('door_opening', 'tool1', ['--timesteps', '20000',
                                                              '--episodes', '2500'])):
            for method in ('ours', 'baseline'):
                yield ('%s_%s_%s_s%d' % (task, tool, method, seed),
                       ['--task', task, '--tool', tool, '--method', method,
                        '--seed', str(seed)] + budget)
    for seed in seeds:
        common = ['--task', 'object_moving', '--tool', 'tool1', '--seed', str(seed),
                  '--timesteps', '15000']
        yield ('object_moving_tool1_ours_log_s%d' % seed,
               common + ['--method', 'ours', '--arn-mode', 'log'])
        yield ('object_moving_tool1_static_s%d' % seed, common + ['--method', 'static'])
        yield ('object_moving_tool1_torque_s%d' % seed, common + ['--method', 'torque'])


def finished(folder: pathlib.Path) -> bool:
    """Return True if the run's log says it completed."""
    log = folder / 'train.log'
    return log.exists() and 'finished' in log.read_text()


def run_one(name, args, out: pathlib.Path) -> str:
    folder = out / name
    if finished(folder):
        return '%s: already finished' % name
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
