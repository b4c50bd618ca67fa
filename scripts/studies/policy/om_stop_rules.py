"""
Object-Moving under the safety envelope: what the stop's reward does to learning.

Trains one in-process run (Tool1, the grid's settings) with the stop reward of ``--rule``:

- ``least``: the base rule of :class:`lifespan_sim.tasks.Task`, the least penalty below
  every completed execution, T lo - (t - 1) hi - (hi - lo);
- ``const``: a constant ``--reward``;
- ``hold``: Object-Moving's rule, holding still from the stop to T less one step's range
  (:meth:`lifespan_sim.tasks.ObjectMovingTask.stop_outcome`, the default);

logs every stop (``stops.jsonl``: step, reason, peak force, reward) and prints the
successes and the median final object-goal distance per 250 episodes. The runs of the
sim_studies doc ("Object-Moving under the rule"):

    env/run.sh python scripts/studies/policy/om_stop_rules.py --rule least \
        --episodes 650 --out out/om_stop/least
    env/run.sh python scripts/studies/policy/om_stop_rules.py --rule const --reward -12 \
        --episodes 1500 --out out/om_stop/const12
    env/run.sh python scripts/studies/policy/om_stop_rules.py --rule hold \
        --episodes 1250 --out out/om_stop/hold

One torch thread: run one per core.
"""

import argparse
import csv
import json
import os
import statistics

import torch


def patch(rule: str, reward: float, log) -> None:
    """Set Object-Moving's stop reward to ``rule`` and log each stop to ``log``."""
    from lifespan_sim import base, tasks
    from lifespan_sim.tasks import Outcome
    if rule == 'least':
        tasks.ObjectMovingTask.stop_outcome = tasks.Task.stop_outcome
    elif rule == 'const':
        tasks.ObjectMovingTask.stop_outcome = (
            lambda self, obs, steps: Outcome(float(reward), False, False))
    finish = base.ToolTaskEnv.finish_step

    def finish_step(self, loads, wrench):
        out = finish(self, loads, wrench)
        if 'envelope_stop' in out[4]:
            log.write(json.dumps({'step': self._steps, 'reason': out[4]['envelope_stop'],
                                  'peak_n': self.last_peak_force_n, 'reward': out[1]}) + '\n')
            log.flush()
        return out

    base.ToolTaskEnv.finish_step = finish_step


def windows(folder: str, size: int = 250):
    """Return [(successes, episodes, median final distance)] per ``size`` episodes."""
    with open(os.path.join(folder, 'episodes.csv')) as f:
        rows = list(csv.DictReader(f))
    return [(sum(r['success'] == 'True' for r in rows[w:w + size]), len(rows[w:w + size]),
             statistics.median(float(r['task_measure']) for r in rows[w:w + size]))
            for w in range(0, len(rows), size)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--rule', choices=('least', 'const', 'hold'), default='hold')
    parser.add_argument('--reward', type=float, default=-12.0, help='the const rule')
    parser.add_argument('--method', default='baseline')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--episodes', type=int, default=1250)
    parser.add_argument('--out', required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    os.makedirs(args.out, exist_ok=True)
    from lifespan_policy import runner
    from lifespan_policy.train import TrainConfig
    with open(os.path.join(args.out, 'stops.jsonl'), 'a') as log:
        patch(args.rule, args.reward, log)
        config = TrainConfig(method=args.method, task='object_moving', tool='tool1',
                             seed=args.seed)
        runner.run(config, 60000, args.out, checkpoint_every=250, episodes=args.episodes)
    with open(os.path.join(args.out, 'stops.jsonl')) as f:
        stops = sum(1 for _ in f)
    print('%s: %d stops; per 250 episodes (successes, median final distance m): %s' % (
        args.rule, stops, ' | '.join('%d/%d %.3f' % w for w in windows(args.out))))


if __name__ == '__main__':
    main()
