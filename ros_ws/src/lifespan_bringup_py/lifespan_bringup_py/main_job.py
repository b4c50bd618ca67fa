"""
``lifespan-demo``: the main job. Train ``ours`` and ``baseline`` through the graph, compare.

0. Tool1's FEA is prepared once (or read from the cache), so that the two graphs do not
   both compute it (their fea_nodes prepare only the graph's tool: the training configs
   turn ``precompute_builtin`` off).
1. Two graphs train at once, one per core, each started by ``lifespan-bringup
   train_object_moving`` in its own namespace (sim_node, fea_node and learner_node on one
   executor): SAC with the life reward (``ours``) and without it (``baseline``), on
   Object-Moving with Tool1, the same seed and budget. A progress bar shows both, with an
   ETA.
2. Both policies are evaluated on the same 100 randomized trials (``lifespan-evaluate``,
   deterministic actions, the RUL of each execution from the FEA).
3. The report folder gets ``summary.md`` (the headline and the tables), ``rul_bars.png``
   (with the improvement factor), ``outcomes.png`` (success and final distance),
   ``rul_training.png``, a heat-map of the tool's element RUL under each policy, and a
   rendered frame of each policy's contact beside where on the tool it pushed.

It is resumable: a finished training run is not run again, and a stopped one continues from
its last checkpoint. The quick scripted pipeline is ``make demo-quick``.
"""

import argparse
import csv
import json
import os
import pathlib
import subprocess
import sys
import time

from lifespan_bringup_py.graph_config import MODES
from lifespan_tools.cli import command

METHODS = ('ours', 'baseline')
#: episodes per run by default: the paper's E = 2,500 (27-28.5k steps on Object-Moving Tool1)
DEFAULT_EPISODES = 2_500
#: the step cap of a run trained to a number of episodes
EPISODES_STEP_CAP = 60_000


def _progress(run: pathlib.Path, episodes: int) -> int:
    """Return the run's timesteps so far, or its episodes when it trains to ``episodes``."""
    try:
        with open(run / 'episodes.csv') as fh:
            rows = list(csv.DictReader(fh))
    except OSError:
        return 0
    if episodes:
        return len(rows)
    return int(rows[-1]['timesteps']) if rows else 0


def prepare_tool(tool: str = 'tool1') -> float:
    """
    Prepare the tool's FEA once, before the two graphs start; return the seconds it took.

    The unit responses go to the disk cache that both graphs' fea_nodes read (the same
    default parameters), so they load it in about a second instead of both computing it
    at once while they train (all six built-in tools: 60.5 s with one BLAS thread on
    this 2-core machine, busy, on 2026-12-20).
    """
    from lifespan_fea.service import FeaServiceConfig, RulService
    t0 = time.time()
    RulService(FeaServiceConfig(tool=tool)).model_for(tool)
    return time.time() - t0


def train(out: pathlib.Path, timesteps: int, seed: int, bar, episodes: int = 0,
          mode: str = 'one_process') -> None:
    """
    Train both methods through two graphs at once; RuntimeError if one fails.

    :param episodes: also stop each run after this many episodes (0: ``timesteps`` only);
        the bar then counts episodes.
    :param mode: each graph's ``lifespan-bringup --mode``: its three nodes on one executor
        (``one_process``) or one process per node (``processes``).
    """
    goal = episodes or timesteps
    procs = {}
    for method in METHODS:
        run = out / 'runs' / method
        if (run / 'finished').exists():
            continue
        run.mkdir(parents=True, exist_ok=True)
        cmd = [sys.executable, '-m', 'lifespan_bringup_py.bringup', 'train_object_moving',
               '--namespace', 'demo_%s' % method, '--mode', mode,
               '--set', 'learner_node.method=%s' % method,
               '--set', 'learner_node.seed=%d' % seed,
               '--set', 'learner_node.timesteps=%d' % timesteps,
               '--set', 'learner_node.episodes=%d' % episodes,
               '--set', 'learner_node.out_dir=%s' % run,
               '--set', 'learner_node.checkpoint_every=10',
               '--set', 'learner_node.tensorboard=false']
        log = open(run / 'train.log', 'a')
        log.write('$ %s\n' % ' '.join(cmd))
        log.flush()
        procs[method] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                          env=dict(os.environ, OMP_NUM_THREADS='1')), log)
    try:
        while True:
            done = sum(min(_progress(out / 'runs' / m, episodes), goal) for m in METHODS)
            bar.update(done - bar.n)
            running = False
            for method, (proc, _) in procs.items():
                code = proc.poll()
                if code is None:
                    running = True
                elif code != 0:
                    raise RuntimeError('training %s failed (exit %d); see %s' % (
                        method, code, out / 'runs' / method / 'train.log'))
            if not running:
                break
            time.sleep(2.0)
    finally:
        for proc, log in procs.values():
            if proc.poll() is None:
                proc.terminate()
                proc.wait(timeout=10)
            log.close()
    for method in procs:
        (out / 'runs' / method / 'finished').write_text('%d\n' % goal)
    bar.update(2 * goal - bar.n)


def evaluate(out: pathlib.Path, trials: int) -> None:
    """Evaluate both runs, one process per run; RuntimeError if one fails."""
    procs = []
    for method in METHODS:
        done = out / 'eval' / ('%s.json' % method)
        if done.exists() and done.stat().st_mtime > (
                out / 'runs' / method / 'checkpoint.zip').stat().st_mtime:
            continue                    # evaluated after its last training
        cmd = [sys.executable, '-m', 'lifespan_policy.evaluate', str(out / 'runs' / method),
               '--trials', str(trials), '--out', str(out / 'eval')]
        log = open(out / 'runs' / method / 'evaluate.log', 'w')
        procs.append((method, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                               env=dict(os.environ, OMP_NUM_THREADS='1')),
                      log))
    for method, proc, log in procs:
        code = proc.wait()
        log.close()
        if code != 0:
            raise RuntimeError('evaluating %s failed (exit %d); see %s' % (
                method, code, out / 'runs' / method / 'evaluate.log'))


def headline(table: dict) -> list:
    """
    Return the summary's first lines: the two policies' figures and the factor.

    The factor is the headline only where both policies reach the report's convergence
    rule (:data:`lifespan_policy.report.CONVERGED`); otherwise it is stated apart.
    """
    from lifespan_policy.report import CONVERGED, converged
    entry = table['object_moving/tool1']
    m = entry['methods']
    imp = entry['improvement_vs_baseline'].get('ours')

    def fig(method, key):           # a table from older evaluations lacks the force keys
        return m[method].get(key, {}).get('mean')
    lines = ['| | ours (life reward) | baseline (task reward only) |', '|---|---|---|']
    for key, text, style in (('success_rate', 'success rate', '%.2f'),
                             ('rul_geomean', 'RUL, geometric mean (executions)', '%.3g'),
                             ('rul_median', 'RUL, median', '%.3g'),
                             ('rul_mean', "RUL, mean (the paper's figure)", '%.3g'),
                             ('life_executions', 'tool life under repeated use, L '
                              '(executions)', '%.3g'),
                             ('task_measure_mean', 'final object-goal distance (m)', '%.3f'),
                             ('broke_in_one_execution', 'trials that broke the tool', '%.0f'),
                             ('peak_force_median_n', 'peak flange force, median (N)', '%.0f'),
                             ('over_force_limit_share',
                              "share of trials over the robot's force limit", '%.2f'),
                             ('envelope_stops', 'trials the safety envelope stopped', '%.0f')):
        a, b = fig('ours', key), fig('baseline', key)
        lines.append('| %s | %s | %s |' % (text, style % a if a is not None else '–',
                                           style % b if b is not None else '–'))
    if not imp:
        return lines
    life = imp.get('life_executions', {}).get('mean')
    factors = '%.3g× (mean RUL), %.3g× (median), %.3g× (geometric mean), %s (life L); ' \
        'success %+.0f points' % (imp['rul_mean']['mean'], imp['rul_median']['mean'],
                                  imp['rul_geomean']['mean'],
                                  '–' if life is None else '%.3g×' % life,
                                  imp['success_points']['mean'])
    rates = {name: fig(name, 'success_rate') for name in METHODS}
    short = [name for name, r in rates.items() if r is None or not converged(r)]
    if not short:
        lines += ['', 'Tool life, ours against baseline: **%s.' % factors.replace('×', '×**', 1)]
        return lines
    lines += ['', 'No comparable factor: %s below %.0f%% success (%s), so the ratio of lives '
              'also measures which policy finished the task (the life reward is paid on '
              "success only; the report's rule, as in rul_bars.png). Apart: %s." % (
                  ' and '.join(short), 100 * CONVERGED,
                  ', '.join('%s %s' % (name, '–' if r is None else '%.2f' % r)
                            for name, r in rates.items()), factors)]
    return lines


def report(out: pathlib.Path, timesteps: int, seed: int, trials: int, elapsed_s: float,
           episodes: int = 0):
    """Write the report folder; return its summary path and the tables."""
    from lifespan_policy.frames import contact_frame
    from lifespan_policy.report import plot_outcomes, write_report
    folder = out / 'report'
    table = write_report(out / 'eval', out / 'runs', folder)
    evals = [json.loads((out / 'eval' / ('%s.json' % m)).read_text()) for m in METHODS]
    plot_outcomes(evals, folder / 'outcomes.png')
    frames = {}
    for method in METHODS:
        frames[method] = contact_frame(out / 'runs' / method, folder / (
            'contact_%s.png' % method), title='%s: the contact with the largest force' % method)
    md = ['# Main job: tool life with and without the life reward', '',
          'SAC trained through the graph (sim_node, fea_node, learner_node) on Object-Moving '
          'with Tool1: %s per method, seed %d, evaluated on the same %d randomized '
          'trials (deterministic actions; RUL from the FEA of each execution). Took %.1f min.'
          % ('%d episodes' % episodes if episodes else '%d steps' % timesteps, seed, trials,
             elapsed_s / 60.0), '']
    md += headline(table)
    md += ['', '![RUL](rul_bars.png)', '', '![outcomes](outcomes.png)', '',
           '![training](rul_training.png)', '']
    for method in METHODS:
        f = frames[method]
        md += ['## %s' % method, '',
               'One execution (trial seed 10000): %s in %d steps; the frame is step %d, '
               'peak contact force %.1f N.' % (
                   'success' if f['success'] else 'failure', f['steps'], f['step'],
                   f['peak_force_n']), '',
               '![contact](contact_%s.png)' % method, '',
               '![heat-map](heatmap_object_moving_tool1_%s.png)' % method, '']
    md += ['## Tables', '', (folder / 'report.md').read_text(), '',
           'One seed and a short budget: the figures of three seeds and more tools are in the '
           'studies of docs/results (`lifespan-reproduce` runs the grid).']
    path = folder / 'summary.md'
    path.write_text('\n'.join(md) + '\n')
    return path, table


def parse_args(argv=None) -> argparse.Namespace:
    """Parse the command line: the paper's E = 2,500 episodes unless a budget is given."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out/main_job')
    parser.add_argument('--timesteps', type=int, default=None,
                        help='training steps per method: the budget when given alone, a cap '
                             'with --episodes (default cap %d)' % EPISODES_STEP_CAP)
    parser.add_argument('--episodes', type=int, default=None,
                        help='train each method for this many episodes (default %d, as in the '
                             'paper; 0: --timesteps only)' % DEFAULT_EPISODES)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--trials', type=int, default=100, help='evaluation trials')
    parser.add_argument('--graph-mode', choices=MODES, default='one_process',
                        help='each graph in one process (its nodes on one executor) or one '
                             'process per node')
    args = parser.parse_args(argv)
    if args.episodes is None:
        args.episodes = 0 if args.timesteps is not None else DEFAULT_EPISODES
    if args.timesteps is None:
        args.timesteps = EPISODES_STEP_CAP
    if args.timesteps < 300 or args.trials < 1 or args.episodes < 0:
        parser.error('--timesteps must be >= 300, --trials >= 1 and --episodes >= 0')
    return args


@command('lifespan-demo')
def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    args = parse_args(argv)
    from tqdm import tqdm
    out = pathlib.Path(args.out).resolve()
    t0 = time.time()
    budget = ('%d episodes' % args.episodes if args.episodes
              else '%d steps' % args.timesteps)
    print('main job: training ours and baseline on Object-Moving Tool1, %s each, '
          'through two graphs (logs: %s/runs/*/train.log)' % (budget, out), flush=True)
    try:
        print('main job: the FEA of Tool1 ready in %.1f s (cached after the first run)'
              % prepare_tool('tool1'), flush=True)
        with tqdm(total=2 * (args.episodes or args.timesteps),
                  unit='episode' if args.episodes else 'step', desc='training',
                  smoothing=0.1, mininterval=2.0) as bar:
            train(out, args.timesteps, args.seed, bar, args.episodes, args.graph_mode)
        print('main job: evaluating both policies on %d trials' % args.trials, flush=True)
        evaluate(out, args.trials)
        print('main job: writing the report', flush=True)
        path, table = report(out, args.timesteps, args.seed, args.trials,
                             time.time() - t0, args.episodes)
    except (RuntimeError, OSError, ValueError) as exc:
        print('main job: %s' % exc, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print('main job: stopped; run it again to continue from the checkpoints',
              file=sys.stderr)
        return 130
    print('\n'.join(headline(table)))
    print('\nmain job: done in %.1f min. Report: %s' % ((time.time() - t0) / 60.0, path))
    return 0


if __name__ == '__main__':
    sys.exit(main())
