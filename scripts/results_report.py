"""
Evaluate the finished runs of the results grid and write the report.

For every finished run of ``scripts/results_grid.py`` without an evaluation yet, runs
``lifespan-evaluate`` (100 trials by default: randomized starts and parameters,
deterministic policy), then ``lifespan-report`` over all of them: ``OUT/report/report.md``,
``report.json``, ``rul_bars.png``, ``rul_training.png`` and the heat-maps.

Run: env/run.sh python scripts/results_report.py --grid out/grid [--trials 100]
"""

import argparse
import pathlib
import subprocess
import sys

from results_grid import finished, grid, ROOT


def has_config(run_dir: pathlib.Path) -> bool:
    from lifespan_policy import checkpoint
    try:
        return bool(checkpoint.load_policy(run_dir / 'checkpoint.zip')[1].get('config'))
    except checkpoint.CheckpointError:
        return False


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--grid', default='out/grid')
    parser.add_argument('--trials', type=int, default=100)
    args = parser.parse_args()
    out = pathlib.Path(args.grid)
    tool = str(ROOT / 'env' / 'ros2-run')
    for name, run_args in grid():
        run_dir = out / name
        if not finished(run_dir) or (out / 'eval' / (name + '.json')).exists():
            continue
        if not has_config(run_dir):
            # Checkpoints of an older version lack the run config: a resume at the end of
            # the budget trains nothing and saves the checkpoint again, with its config.
            subprocess.check_call([tool, 'lifespan_policy', 'lifespan-train', '--out',
                                   str(run_dir), '--resume'] + run_args)
        subprocess.check_call([tool, 'lifespan_policy', 'lifespan-evaluate', str(run_dir),
                               '--trials', str(args.trials), '--out', str(out / 'eval')])
    return subprocess.call([tool, 'lifespan_policy', 'lifespan-report', str(out / 'eval'),
                            '--runs', str(out), '--out', str(out / 'report')])


if __name__ == '__main__':
    sys.exit(main())
