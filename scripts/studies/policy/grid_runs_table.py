"""
Per-run table of a ``lifespan-reproduce`` folder: training success by window, evaluation.

One row per run that has an evaluation (``OUT/eval/<run>.json``): the training success per
``--window`` episodes (``OUT/<run>/episodes.csv``), the steps its episodes took, and the
evaluation's success, mean and median RUL and how many trials broke the tool in one
execution. Markdown on standard output.

With ``--forces`` the envelope's columns (stops, peak flange force, L with its interval)
and the factors ours / baseline per seed. Usage::

    env/run.sh python scripts/studies/policy/grid_runs_table.py docs/results/grid_e2500
    env/run.sh python scripts/studies/policy/grid_runs_table.py docs/results/grid_envelope \
        --forces --window 250
"""

import argparse
import csv
import json
import pathlib

from lifespan_policy.report import converged, label


def training(path: pathlib.Path, window: int):
    """Return (success share per window of episodes, episodes, steps) of an episode log."""
    if not path.exists():
        return [], 0, 0
    with open(path) as f:
        rows = list(csv.DictReader(f))
    ok = [r['success'] == 'True' for r in rows]
    shares = [sum(ok[i:i + window]) / len(ok[i:i + window]) for i in range(0, len(ok), window)]
    return shares, len(rows), int(rows[-1]['timesteps']) if rows else 0


def rows(folder: pathlib.Path, window: int):
    """Return one table row (a dict) per evaluated run, ordered by task, tool, seed, method."""
    found = []
    for path in sorted((folder / 'eval').glob('*.json')):
        report = json.loads(path.read_text())
        c, s = report['config'], report['summary']
        shares, episodes, steps = training(folder / path.stem / 'episodes.csv', window)
        found.append({'task': c['task'], 'tool': c['tool'], 'seed': c['seed'],
                      'method': label(c), 'shares': shares,
                      'episodes': episodes, 'steps': steps, 'success': s['success_rate'],
                      'mean': s['rul_mean'], 'median': s['rul_median'],
                      'broke': s['broke_in_one_execution'], 'trials': s['trials'],
                      'stops': s.get('envelope_stops'), 'peak': s.get('peak_force_median_n'),
                      'peak_max': s.get('peak_force_max_n'), 'life': s.get('life_executions'),
                      'life_low': s.get('life_low'), 'life_high': s.get('life_high')})
    order = {'ours': 0, 'baseline': 1, 'static': 2, 'torque': 3, 'ours_damage': 4}
    found.sort(key=lambda r: (r['task'], r['tool'], r['seed'], order.get(r['method'], 9)))
    return found


def print_forces(found, window: int) -> None:
    """
    Print the runs with the envelope's columns, then the factors per seed.

    Ours / baseline, and ours_damage / baseline and / ours where ours_damage was run.
    """
    print('| task | tool | seed | method | training success per %d episodes | eval success '
          '| envelope stops | peak force, median / max (N) | mean RUL | median RUL | L (90%%) |'
          % window)
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for r in found:
        print('| %s | %s | %d | %s | %s | %.2f | %d | %.0f / %.0f | %.3g | %.3g | %.3g '
              '(%.3g-%.3g) |' % (
                  r['task'], r['tool'], r['seed'], r['method'],
                  ', '.join('%.2f' % x for x in r['shares']), r['success'], r['stops'],
                  r['peak'], r['peak_max'], r['mean'], r['median'], r['life'],
                  r['life_low'], r['life_high']))
    by = {}
    for r in found:
        by.setdefault((r['task'], r['tool'], r['seed']), {})[r['method']] = r
    pairs = [('ours', 'baseline')] + [('ours_damage', against) for against in (
        'baseline', 'ours') if any('ours_damage' in m for m in by.values())]
    for method, against in pairs:
        print('\n| task | tool | seed | %s / %s, mean RUL | median RUL | L |' % (method, against))
        print('|---|---|---|---|---|---|')
        for (task, tool, seed), m in sorted(by.items()):
            if method in m and against in m:
                o, b = m[method], m[against]
                # a factor of a run that did not learn the task measures that, not the tool
                apart = ('' if converged(o['success'], b['success']) else
                         ' (success %.2f / %.2f: not comparable)' % (o['success'], b['success']))
                print('| %s | %s | %d | %.3gx | %.3gx | %.3gx%s |' % (
                    task, tool, seed, o['mean'] / b['mean'], o['median'] / b['median'],
                    o['life'] / b['life'], apart))


def main(argv=None) -> int:
    """Print the table of a reproduce folder."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('folder', type=pathlib.Path)
    parser.add_argument('--window', type=int, default=500, help='episodes per training window')
    parser.add_argument('--forces', action='store_true',
                        help="the envelope's columns (stops, peak force, L) and the factors")
    args = parser.parse_args(argv)
    found = rows(args.folder, args.window)
    if args.forces:
        print_forces(found, args.window)
        return 0
    print('| task | tool | seed | method | training success per %d episodes | episodes '
          '(steps) | eval success | mean RUL | median RUL | broke in one execution |'
          % args.window)
    print('|---|---|---|---|---|---|---|---|---|---|')
    for r in found:
        print('| %s | %s | %d | %s | %s | %d (%d) | %.2f | %.3g | %.3g | %d of %d |' % (
            r['task'], r['tool'], r['seed'], r['method'],
            ', '.join('%.2f' % x for x in r['shares']), r['episodes'], r['steps'],
            r['success'], r['mean'], r['median'], r['broke'], r['trials']))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
