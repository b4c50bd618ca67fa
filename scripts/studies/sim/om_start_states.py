r"""
Where in the start region an Object-Moving policy fails: success inside and outside a corner.

Every evaluation of ``lifespan-reproduce`` runs the same trials (``eval_seed`` 10000), so
the trials' start states are the same in every run. This script rebuilds each trial's
start observation (obs = (ee - object, object - goal) in the table plane, m) by resetting
the task with the trial's ``episode_seed`` and splits the evaluation's success by a corner
of the start region: the end effector more than ``--ee-y`` m to the +y side of the object
and the object more than ``--goal-y`` m to the -y side of the goal (``obs[1] > ee_y and
obs[3] < -goal_y``), the starts from which the object must be pushed 3-5 cm sideways from
the wrong side of it. Markdown on standard output.

Run (the figures in docs/results/policy_sessions, 2026-12-24)::

    env/run.sh python scripts/studies/sim/om_start_states.py --tool tool3 \
        'docs/results/grid_*/eval/object_moving_tool3_*.json'
"""

import argparse
import glob
import json

import numpy as np


def start_observations(tool: str, seeds) -> dict:
    """Return {episode_seed: start observation} of Object-Moving with ``tool``."""
    import gymnasium as gym
    import lifespan_sim  # noqa: F401 - registers the tasks
    env = gym.make('lifespan/ObjectMoving-v0', tool=tool)
    try:
        return {s: env.reset(seed=int(s))[0].copy() for s in sorted(set(seeds))}
    finally:
        env.close()


def split(trials, starts: dict, ee_y: float, goal_y: float):
    """Return (success share overall, trials in the corner, share there, share elsewhere)."""
    inside = np.array([starts[t['episode_seed']][1] > ee_y and
                       starts[t['episode_seed']][3] < -goal_y for t in trials])
    ok = np.array([bool(t['success']) for t in trials])

    def share(mask):
        return float(ok[mask].mean()) if mask.any() else float('nan')
    return float(ok.mean()), int(inside.sum()), share(inside), share(~inside)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0].strip())
    parser.add_argument('evaluations', nargs='+', help='eval JSON files or glob patterns')
    parser.add_argument('--tool', default='tool3')
    parser.add_argument('--ee-y', type=float, default=0.01)
    parser.add_argument('--goal-y', type=float, default=0.03)
    args = parser.parse_args(argv)
    paths = sorted({p for pattern in args.evaluations for p in glob.glob(pattern)})
    if not paths:
        parser.error('no evaluation file matches %s' % args.evaluations)
    runs = [json.load(open(p)) for p in paths]
    starts = start_observations(args.tool, [t['episode_seed'] for r in runs for t in r['trials']])
    print('| run | success | trials in the corner | success there | success elsewhere |')
    print('|---|---|---|---|---|')
    for run in runs:
        total, n, inside, outside = split(run['trials'], starts, args.ee_y, args.goal_y)
        print('| %s | %.2f | %d | %.2f | %.2f |' % (run['run'], total, n, inside, outside))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
