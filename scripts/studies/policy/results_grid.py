"""
The first-results grid of docs/results/policy_sessions, on ``lifespan-reproduce``'s runner.

Object-Moving Tool1 and Tool2, ``ours`` and ``baseline``, 15,000 steps (about 900
episodes), seeds 0-2; Door-Opening Tool1 at E = 2,500; log ARN (``--arn-mode log``, the
``_log`` runs) on both tools; ``static`` and ``torque`` on Tool1. Each run is trained (or
resumed, or skipped when finished) and evaluated on 100 trials, one run per core, into
``OUT/<run>/`` and ``OUT/eval/``; then ``OUT/report/`` (lifespan-report and paper.md).

Run: env/run.sh python scripts/studies/policy/results_grid.py --out out/grid --workers 2 \
    [--only PATTERN]
"""

import argparse
import fnmatch
import pathlib
import sys

from lifespan_bringup_py.reproduce import Run, run_local, write_reports

OM = ('--timesteps', '15000')
DOOR = ('--timesteps', '20000', '--episodes', '2500')
LOG = ('log', ('--arn-mode', 'log'))


def grid():
    """Return the runs, most important first."""
    runs = []
    for seed in (0, 1):
        runs += [Run('object_moving', t, m, seed, OM) for t in ('tool1', 'tool2')
                 for m in ('ours', 'baseline')]
        if seed == 0:
            runs += [Run('door_opening', 'tool1', m, 0, DOOR) for m in ('ours', 'baseline')]
            runs += [Run('object_moving', t, 'ours', 0, OM, LOG) for t in ('tool1', 'tool2')]
    runs += [Run('object_moving', t, m, 2, OM) for t in ('tool1', 'tool2')
             for m in ('ours', 'baseline')]
    runs += [Run('object_moving', 'tool1', m, 0, OM) for m in ('static', 'torque')]
    runs += [Run('object_moving', 'tool1', 'ours', s, OM, LOG) for s in (1, 2)]
    runs += [Run('door_opening', 'tool1', m, s, DOOR) for s in (1, 2)
             for m in ('ours', 'baseline')]
    return runs


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--out', default='out/grid')
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--trials', type=int, default=100)
    parser.add_argument('--only', default='*', help='fnmatch pattern over run names')
    parser.add_argument('--list', action='store_true', help='print the runs and exit')
    args = parser.parse_args()
    runs = [r for r in grid() if fnmatch.fnmatch(r.name, args.only)]
    if args.list:
        for r in runs:
            print(r.name, ' '.join(r.train_args()))
        return 0
    out = pathlib.Path(args.out).resolve()
    results = run_local(runs, out, args.workers, args.trials)
    print(write_reports(out).read_text())
    return 1 if any(r['status'] != 'done' for r in results) else 0


if __name__ == '__main__':
    sys.exit(main())
