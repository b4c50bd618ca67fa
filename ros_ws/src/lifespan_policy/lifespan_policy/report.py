"""
The results report: tables, improvement factors and plots from evaluated runs.

``lifespan-report EVAL_DIR --runs RUNS_DIR --out REPORT_DIR`` reads the
``lifespan-evaluate`` JSON files of EVAL_DIR (and each run's ``episodes.csv`` in RUNS_DIR)
and writes:

- ``report.json``: per (task, tool, method) the summaries over seeds (mean ± std of each
  figure), and the improvement factors of every method against ``baseline``, paired by
  seed (ratio of the mean, median and geometric-mean RUL);
- ``report.md``: the same as tables;
- ``rul_bars.png``: the geometric-mean and mean RUL per method (log scale, error bars over
  seeds), one panel per task and tool, with the improvement factors against baseline;
- ``rul_training.png``: the RUL over training (rolling median of log10 RUL of the
  successful episodes, per seed), one panel per task and tool;
- ``heatmap_<task>_<tool>_<method>.png``: the element RUL map of the tool under each
  policy, from the mean element damage over its evaluation trials (seeds pooled).

:func:`plot_outcomes` draws each policy's success rate and task measure per trial (the
main job's ``outcomes.png``).
"""

import argparse
import csv
import json
import math
import pathlib
import sys
from typing import Dict, List

from lifespan_tools.atomic import atomic_write
from lifespan_tools.cli import command
import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402, I100 - after selecting the backend
import numpy as np  # noqa: E402

FIGURES = ('success_rate', 'rul_mean', 'rul_median', 'rul_geomean', 'task_measure_mean',
           'rul_refused', 'broke_in_one_execution', 'peak_force_median_n',
           'over_force_limit_share', 'envelope_stops', 'life_executions',
           'life_executions_capped')
#: The factors against the baseline: on the paper's mean RUL (and its median, geometric
#: mean) and on the tool's life under repeated use, L (lifespan_policy.tool_life).
RATIOS = ('rul_mean', 'rul_median', 'rul_geomean', 'life_executions')


def measure_label(task: str) -> str:
    """Return the report's label of a task's measure (its TaskSpec), with its unit."""
    from lifespan_sim.tasks import task_entry
    return task_entry(task).measure_label


def label(config: Dict) -> str:
    """Return the method label of a run config (``ours_log`` for log ARN)."""
    method = config['method']
    if method in ('ours', 'torque') and config.get('arn_mode') == 'log':
        method += '_log'
    return method


def group(reports: List[Dict]) -> Dict:
    """
    Return {(task, tool): {method: {seed: report}}}.

    Two runs of one task, tool, method and seed that differ in another setting (the
    minibatch, a task override) would average as one: refused (ValueError), as their
    figures belong in reports of their own.
    """
    out = {}
    for r in reports:
        c = r['config']
        seeds = out.setdefault((c['task'], c['tool']), {}).setdefault(label(c), {})
        if c['seed'] in seeds:
            other = seeds[c['seed']]['config']
            differ = sorted(k for k in set(c) | set(other) if c.get(k) != other.get(k))
            raise ValueError('two runs of %s %s %s seed %d (they differ in %s): report them '
                             'from separate folders' % (c['task'], c['tool'], label(c),
                                                        c['seed'], ', '.join(differ) or
                                                        'nothing'))
        seeds[c['seed']] = r
    return out


def _pm(values) -> Dict:
    v = np.array([x for x in values if x is not None], dtype=float)
    if not len(v):
        return {'mean': None, 'std': None, 'n': 0}
    return {'mean': float(np.mean(v)), 'std': float(np.std(v)), 'n': int(len(v))}


def _ratios(seeds: Dict, base: Dict, f: str) -> List[float]:
    """Per seed both have, figure ``f`` of the method over baseline's (baseline's > 0)."""
    pairs = [(seeds[k]['summary'].get(f), base[k]['summary'].get(f))
             for k in sorted(set(seeds) & set(base))]
    return [a / b for a, b in pairs if a and b and b > 0]


def tables(grouped: Dict) -> Dict:
    """Return the summaries over seeds and the improvement factors (module docstring)."""
    out = {}
    for (task, tool), methods in sorted(grouped.items()):
        entry = {'methods': {}, 'improvement_vs_baseline': {}}
        for method, seeds in sorted(methods.items()):
            entry['methods'][method] = {'seeds': sorted(seeds)}
            for f in FIGURES:
                # .get: evaluations made before a figure existed have none of it
                entry['methods'][method][f] = _pm([s['summary'].get(f) for s in seeds.values()])
        base = methods.get('baseline', {})
        for method, seeds in sorted(methods.items()):
            if method == 'baseline':
                continue
            paired = sorted(set(seeds) & set(base))
            entry['improvement_vs_baseline'][method] = {'seeds': paired}
            for f in RATIOS:
                entry['improvement_vs_baseline'][method][f] = _pm(_ratios(seeds, base, f))
            entry['improvement_vs_baseline'][method]['success_points'] = _pm([
                100 * (seeds[k]['summary']['success_rate'] - base[k]['summary']['success_rate'])
                for k in paired])
        out['%s/%s' % (task, tool)] = entry
    return out


def _fmt(pm: Dict, style: str = '%.3g') -> str:
    if pm['mean'] is None:
        return '–'
    return (style + ' ± ' + style) % (pm['mean'], pm['std'])


def markdown(table: Dict) -> str:
    """Return the tables as markdown."""
    lines = []
    for key, entry in table.items():
        task = key.split('/')[0]
        lines += ['### %s' % key, '',
                  '| method | seeds | success | RUL mean | RUL median | RUL geo. mean | '
                  'life L (executions) | %s | '
                  'refused | broke in one | peak force, median (N) | over the force limit '
                  '| envelope stops |' % measure_label(task),
                  '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
        for method, m in entry['methods'].items():
            lines.append('| %s | %d | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |' % (
                method, len(m['seeds']), _fmt(m['success_rate'], '%.2f'), _fmt(m['rul_mean']),
                _fmt(m['rul_median']), _fmt(m['rul_geomean']), _fmt(m['life_executions']),
                _fmt(m['task_measure_mean'], '%.3f'), _fmt(m['rul_refused'], '%.1f'),
                _fmt(m['broke_in_one_execution'], '%.1f'),
                _fmt(m['peak_force_median_n'], '%.0f'),
                _fmt(m['over_force_limit_share'], '%.2f'), _fmt(m['envelope_stops'], '%.1f')))
        if entry['improvement_vs_baseline']:
            lines += ['', "| against baseline | paired seeds | mean RUL (the paper's) | "
                      'median RUL | geo. mean RUL | life L | success (points) |',
                      '|---|---|---|---|---|---|---|']
            for method, imp in entry['improvement_vs_baseline'].items():
                lines.append('| %s | %d | %s× | %s× | %s× | %s× | %s |' % (
                    method, len(imp['seeds']), _fmt(imp['rul_mean']), _fmt(imp['rul_median']),
                    _fmt(imp['rul_geomean']), _fmt(imp['life_executions']),
                    _fmt(imp['success_points'], '%+.0f')))
        lines.append('')
    return '\n'.join(lines)


def _legend_or(ax, empty: str) -> None:
    """Draw the legend, or ``empty`` in the middle of a panel with nothing drawn."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, empty, ha='center', transform=ax.transAxes)


#: A factor is comparable only on a seed where both methods reach this success rate:
#: elsewhere it measures which method converged, not the life reward (R_life is positive
#: only on success, so it also acts as a success bonus).
CONVERGED = 0.9


def read_report(path: pathlib.Path) -> dict:
    """Return one lifespan-evaluate report; ValueError naming the file if it is not JSON."""
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise ValueError('%s: not a lifespan-evaluate report (not JSON: %s)'
                         % (path, exc)) from exc


def converged(*success_rates: float) -> bool:
    """Return whether every method of a seed reached :data:`CONVERGED` success."""
    return min(success_rates) >= CONVERGED


def _bar_factors(methods: Dict) -> List[str]:
    """
    Return one line per method: its mean-RUL factor over baseline, geometric mean over seeds.

    The same rules as the grid's paper table: per seed the ratio of the mean RULs, then the
    geometric mean of those ratios (an arithmetic mean would be one seed's outlier), over
    the seeds where both methods reach :data:`CONVERGED` success; the other seeds are
    counted apart.
    """
    base = methods.get('baseline', {})
    lines = []
    for method, seeds in sorted(methods.items()):
        if method == 'baseline':
            continue
        paired = sorted(set(seeds) & set(base))
        both = [k for k in paired if converged(seeds[k]['summary']['success_rate'],
                                               base[k]['summary']['success_rate'])]
        ratios = [r for r in _ratios({k: seeds[k] for k in both}, base, 'rul_mean') if r > 0]
        apart = len(paired) - len(both)
        note = '%d seed%s apart: success < %.0f%%' % (
            apart, '' if apart == 1 else 's', 100 * CONVERGED)
        if ratios:
            lines.append('%s / baseline, mean RUL: %.3g× (geometric mean of %d seed%s)' % (
                method, float(np.exp(np.mean(np.log(ratios)))), len(ratios),
                '' if len(ratios) == 1 else 's'))
            if apart:
                lines.append('(%s / baseline: %s)' % (method, note))
        elif apart:
            lines.append('%s / baseline: no factor (%s)' % (method, note))
    return lines


def plot_bars(grouped: Dict, path: pathlib.Path) -> None:
    """Draw ``rul_bars.png`` (module docstring)."""
    keys = sorted(grouped)
    fig, axes = plt.subplots(1, len(keys), figsize=(5.4 * len(keys), 4.2), squeeze=False)
    for ax, key in zip(axes[0], keys):
        methods = sorted(grouped[key])
        for i, method in enumerate(methods):
            runs = list(grouped[key][method].values())
            for j, (f, colour) in enumerate((('rul_geomean', 'tab:blue'),
                                             ('rul_mean', 'tab:orange'))):
                v = np.array([r['summary'][f] for r in runs if r['summary'][f]], dtype=float)
                v = v[v > 0]
                if not len(v):
                    continue
                logs = np.log10(v)
                ax.bar(i + 0.38 * (j - 0.5), 10 ** logs.mean(), width=0.36, color=colour,
                       label=('geometric mean', 'mean')[j] if i == 0 else None)
                ax.errorbar(i + 0.38 * (j - 0.5), 10 ** logs.mean(),
                            yerr=[[10 ** logs.mean() - 10 ** (logs.mean() - logs.std())],
                                  [10 ** (logs.mean() + logs.std()) - 10 ** logs.mean()]],
                            color='black', capsize=3)
                ax.plot(np.full(len(v), i + 0.38 * (j - 0.5)), v, '.', color='black', ms=4)
        ax.set_yscale('log')
        ax.set_xticks(range(len(methods)))
        ax.set_xticklabels(methods, rotation=20)
        ax.set_ylabel('RUL (executions), evaluation trials')
        ax.set_title('\n'.join(['%s, %s' % key] + _bar_factors(grouped[key])), fontsize=9)
        _legend_or(ax, 'no positive RUL to draw\n(the tool broke in every trial)')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_outcomes(evals: List[Dict], path: pathlib.Path) -> None:
    """
    Draw ``outcomes.png``: each policy's success rate and its task measure per trial.

    :param evals: ``lifespan-evaluate`` reports of one task (each with its ``trials``).
    """
    names = [label(e['config']) for e in evals]
    task = evals[0]['config']['task']
    fig, (ax_s, ax_m) = plt.subplots(1, 2, figsize=(8.5, 3.6))
    rates = [e['summary']['success_rate'] for e in evals]
    ax_s.bar(range(len(evals)), rates, color='tab:green')
    for i, r in enumerate(rates):
        ax_s.text(i, r + 0.02, '%.2f' % r, ha='center', fontsize=8)
    ax_s.set_xticks(range(len(evals)))
    ax_s.set_xticklabels(names)
    ax_s.set_ylim(0, 1.12)
    ax_s.set_ylabel('success rate (%d trials)' % evals[0]['summary']['trials'])
    values = [[t['task_measure'] for t in e['trials'] if math.isfinite(t['task_measure'])]
              for e in evals]
    ax_m.boxplot(values, showmeans=True)
    ax_m.set_xticks(range(1, len(evals) + 1))
    ax_m.set_xticklabels(names)
    ax_m.set_ylabel(measure_label(task))
    from lifespan_sim.tasks import make_task
    what, threshold = make_task(task)[0].success_threshold()
    ax_m.axhline(threshold, color='grey', ls='--', lw=0.8, label='%s (default)' % what)
    ax_m.legend(fontsize=8)
    fig.suptitle('%s, %s: task outcome' % (task, evals[0]['config']['tool']))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def read_episodes(path: pathlib.Path) -> List[Dict]:
    """Return the rows of a run's episodes.csv (numbers parsed)."""
    with open(path) as fh:
        return [{'episode': int(r['episode']), 'success': r['success'] == 'True',
                 'rul': float(r['rul']) if r['rul'] not in ('', 'nan') else math.nan}
                for r in csv.DictReader(fh)]


def plot_training(grouped: Dict, runs_dir: pathlib.Path, path: pathlib.Path,
                  window: int = 50) -> None:
    """Draw ``rul_training.png`` (module docstring)."""
    keys = sorted(grouped)
    fig, axes = plt.subplots(1, len(keys), figsize=(4.8 * len(keys), 4), squeeze=False)
    colours = dict(zip(('baseline', 'ours', 'ours_log', 'static', 'torque', 'torque_log'),
                       plt.rcParams['axes.prop_cycle'].by_key()['color']))
    for ax, key in zip(axes[0], keys):
        for method, seeds in sorted(grouped[key].items()):
            for n, report in enumerate(seeds.values()):
                csv_path = runs_dir / report['run'] / 'episodes.csv'
                if not csv_path.exists():
                    continue
                rows = [r for r in read_episodes(csv_path)
                        if r['success'] and math.isfinite(r['rul']) and r['rul'] > 0]
                if len(rows) < window:
                    continue
                x = np.array([r['episode'] for r in rows])
                y = np.log10([r['rul'] for r in rows])
                med = np.array([np.median(y[max(0, i - window + 1):i + 1])
                                for i in range(len(y))])
                ax.plot(x[window - 1:], med[window - 1:], color=colours.get(method, 'grey'),
                        lw=1.2, alpha=0.85, label=method if n == 0 else None)
        ax.set_xlabel('training episode')
        ax.set_ylabel('log10 RUL, successful episodes (rolling median of %d)' % window)
        ax.set_title('%s, %s' % key)
        _legend_or(ax, 'no successful episode with a positive RUL')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_heatmaps(grouped: Dict, out: pathlib.Path) -> List[pathlib.Path]:
    """Draw one element-RUL map per (task, tool, method); return the paths."""
    from lifespan_fea.mesh import mesh_tool
    from lifespan_fea.plots import plot_rul
    from lifespan_fea.rul import FeaConfig
    from lifespan_tools.tool import load_tool
    paths = []
    for (task, tool_id), methods in sorted(grouped.items()):
        tool = load_tool(tool_id)
        mesh = mesh_tool(tool, FeaConfig().mesh)
        for method, seeds in sorted(methods.items()):
            maps = [np.array(r['mean_element_damage']) for r in seeds.values()
                    if r.get('mean_element_damage') is not None]
            if not maps:
                continue
            trials = sum(r['summary']['trials'] for r in seeds.values())
            path = out / ('heatmap_%s_%s_%s.png' % (task, tool_id, method))
            plot_rul(tool, mesh, np.mean(maps, axis=0), path,
                     title='%s, %s, %s: element RUL,\nmean damage of %d trials'
                     % (task, tool_id, method, trials))
            paths.append(path)
    return paths


def write_report(eval_dir, runs_dir, out_dir) -> Dict:
    """Write every file of the report (module docstring); return the tables."""
    eval_dir, out = pathlib.Path(eval_dir), pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    reports = [read_report(p) for p in sorted(eval_dir.glob('*.json'))]
    reports = [r for r in reports if 'summary' in r and 'config' in r]
    if not reports:
        raise ValueError('no lifespan-evaluate reports in %s' % eval_dir)
    grouped = group(reports)
    table = tables(grouped)
    atomic_write(out / 'report.json', json.dumps(table, indent=1))
    atomic_write(out / 'report.md', markdown(table))
    plot_bars(grouped, out / 'rul_bars.png')
    plot_training(grouped, pathlib.Path(runs_dir), out / 'rul_training.png')
    plot_heatmaps(grouped, out)
    return table


@command('lifespan-report')
def main(argv=None) -> int:
    """Command-line entry (``lifespan-report``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('eval_dir', help='folder of lifespan-evaluate JSON files')
    parser.add_argument('--runs', required=True, help='folder of the run folders')
    parser.add_argument('--out', required=True)
    args = parser.parse_args(argv)
    try:
        table = write_report(args.eval_dir, args.runs, args.out)
    except (OSError, ValueError) as exc:
        print('lifespan-report: %s' % exc, file=sys.stderr)
        return 2
    print(markdown(table))
    return 0


if __name__ == '__main__':
    sys.exit(main())
