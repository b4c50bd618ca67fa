"""
Summarise the runs of scripts/train_first_results.py (out/first/*_eval.json) as a table.

Per method: the success rate, the RULs (mean, median, geometric mean) and the final
object-goal distance, as mean ± std over seeds; then the improvement factors of `ours`
against `baseline`, seed by seed (same seed paired), as mean ± std.
Run: env/run.sh python scripts/first_results_table.py [FOLDER]
"""

import json
import pathlib
import sys

import numpy as np


def main() -> None:
    folder = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else 'out/first')
    runs = [json.loads(p.read_text()) for p in sorted(folder.glob('*_eval.json'))]
    by = {}
    for r in runs:
        by.setdefault(r['method'], {})[r['seed']] = r

    def pm(values, fmt):
        return (fmt + ' ± ' + fmt) % (np.mean(values), np.std(values))
    print('| method | seeds | success | RUL mean | RUL median | RUL geo. mean '
          '| final distance (m) |')
    print('|---|---|---|---|---|---|---|')
    for method, seeds in sorted(by.items()):
        rs = list(seeds.values())
        print('| %s | %d | %s | %s | %s | %s | %s |' % (
            method, len(rs), pm([r['success_rate'] for r in rs], '%.2f'),
            pm([r['rul_mean'] for r in rs], '%.3g'), pm([r['rul_median'] for r in rs], '%.3g'),
            pm([r['rul_geomean'] for r in rs], '%.3g'),
            pm([r['final_distance_m_mean'] for r in rs], '%.3f')))
    if 'ours' in by and 'baseline' in by:
        common = sorted(set(by['ours']) & set(by['baseline']))
        for key in ('rul_mean', 'rul_median', 'rul_geomean'):
            f = [by['ours'][s][key] / by['baseline'][s][key] for s in common]
            print('ours / baseline, %s: %s over %d seeds' % (key, pm(f, '%.0f'), len(common)))


if __name__ == '__main__':
    main()
