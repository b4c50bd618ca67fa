"""
Steps/s at the paper's budget: one in-process run and one graph run at once, one per core.

The same run (task, tool, method, seed, E episodes) is trained twice at the same time:

- in-process: ``python -m lifespan_policy.runner`` (what ``lifespan-reproduce`` runs);
- graph: ``lifespan-bringup train_<task>`` in one process (sim_node, fea_node and
  learner_node on one executor, what ``make demo`` runs), in a namespace of its own.

Both with one torch/BLAS thread, checkpoints every 25 episodes, no tensorboard. When both
have finished, each line gives the wall time, the steps and episodes trained, the steps/s
and the graph's ratio to in-process. The graph reproduces in-process training exactly, so
both train the same steps (7,800 for the door on 2026-12-17); compare steps/s. The machine
is shared: read the ratio.

With ``--resume-from RUN`` (a finished run's folder: its ``checkpoint.zip``) both set-ups
start from that checkpoint instead of from nothing and train ``--more`` further episodes:
the regime at the end of a budget run (a trained policy, short episodes, a full replay
buffer) in minutes instead of the whole run. Task, tool, method and seed are the
checkpoint's.

Run: env/run.sh python scripts/bench/bench_budget.py --task door_opening [--tool tool1]
     [--method ours] [--seed 0] [--episodes 2500] [--out out/bench_budget]
     env/run.sh python scripts/bench/bench_budget.py --resume-from out/grid/RUN [--more 300]
"""

import argparse
import csv
import json
import os
import pathlib
import shutil
import subprocess
import sys
import time
import zipfile

import yaml


def _episodes(run: pathlib.Path):
    """Return (episodes, steps) of a finished run's episode log."""
    with open(run / 'episodes.csv') as fh:
        rows = list(csv.DictReader(fh))
    return len(rows), int(rows[-1]['timesteps']) if rows else 0


def _log_written(run: pathlib.Path, seen: list):
    """Return (time, steps) if the run's episode log changed since the last mark, else None."""
    try:
        mtime = (run / 'episodes.csv').stat().st_mtime
    except OSError:
        return None
    if seen and seen[-1][2] == mtime:
        return None
    try:
        _, steps = _episodes(run)
    except (OSError, ValueError, KeyError):
        return None
    return time.monotonic(), steps, mtime


def checkpoint_state(path: pathlib.Path) -> dict:
    """Return the ``state.json`` of a checkpoint (its config, rows and timesteps)."""
    with zipfile.ZipFile(path) as zf:
        return json.loads(zf.read('state.json'))


def graph_config(task: str, tool: str, path: pathlib.Path) -> None:
    """Write the shipped ``train_<task>`` graph config with ``tool`` to ``path``."""
    from lifespan_bringup_py.bringup import resolve
    data = yaml.safe_load(resolve('train_%s' % task).read_text())
    data['tool'] = tool
    path.write_text(yaml.safe_dump(data))


def commands(args, out: pathlib.Path) -> dict:
    """Return the two set-ups' command lines, by name (the graph's config written to OUT)."""
    graph_config(args.task, args.tool, out / 'graph.yaml')
    inproc = [sys.executable, '-m', 'lifespan_policy.runner', '--out', str(out / 'in_process'),
              '--task', args.task, '--tool', args.tool, '--method', args.method,
              '--seed', str(args.seed), '--timesteps', str(args.cap),
              '--episodes', str(args.episodes), '--checkpoint-every', '25'] + (
                  ['--resume'] if args.resume_from else [])
    graph = [sys.executable, '-m', 'lifespan_bringup_py.bringup', str(out / 'graph.yaml'),
             '--namespace', 'bench_budget',
             '--set', 'learner_node.method=%s' % args.method,
             '--set', 'learner_node.seed=%d' % args.seed,
             '--set', 'learner_node.timesteps=%d' % args.cap,
             '--set', 'learner_node.episodes=%d' % args.episodes,
             '--set', 'learner_node.out_dir=%s' % (out / 'graph'),
             '--set', 'learner_node.checkpoint_every=25',
             '--set', 'learner_node.resume=%s' % ('true' if args.resume_from else 'false'),
             '--set', 'learner_node.tensorboard=false']
    return {'in-process': inproc, 'graph, one process': graph}


def main(argv=None) -> int:
    """Command-line entry (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--task', choices=('object_moving', 'door_opening'))
    parser.add_argument('--tool', default='tool1')
    parser.add_argument('--method', default='ours')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--episodes', type=int, default=2500)
    parser.add_argument('--cap', type=int, default=60000, help='step cap of each run')
    parser.add_argument('--out', default='out/bench_budget')
    parser.add_argument('--resume-from', default='', metavar='RUN',
                        help="start both from RUN/checkpoint.zip (the checkpoint's task, "
                             'tool, method and seed)')
    parser.add_argument('--more', type=int, default=300,
                        help='with --resume-from: episodes to train beyond the checkpoint')
    args = parser.parse_args(argv)
    start = (0, 0)              # (episodes, steps) both set-ups resume from
    if args.resume_from:
        ckpt = pathlib.Path(args.resume_from) / 'checkpoint.zip'
        if not ckpt.is_file():
            parser.error('%s: no checkpoint.zip there' % args.resume_from)
        state = checkpoint_state(ckpt)
        c = state['config']
        args.task, args.tool, args.method, args.seed = (c['task'], c['tool'], c['method'],
                                                        int(c['seed']))
        done, steps = len(state['rows']), int(state['num_timesteps'])
        args.episodes, args.cap = done + args.more, steps + args.cap
        start = (done, steps)
    elif not args.task:
        parser.error('--task is required (or --resume-from)')
    out = pathlib.Path(args.out).resolve() / ('%s_%s_%s_s%d%s' % (
        args.task, args.tool, args.method, args.seed, '_resumed' if args.resume_from else ''))
    if out.exists() and any(out.iterdir()):
        parser.error('%s exists: a benchmark starts from nothing' % out)
    out.mkdir(parents=True, exist_ok=True)
    if args.resume_from:
        for sub in ('in_process', 'graph'):
            (out / sub).mkdir()
            shutil.copyfile(ckpt, out / sub / 'checkpoint.zip')
    env = dict(os.environ, OMP_NUM_THREADS='1', MKL_NUM_THREADS='1')
    procs = {}
    for name, cmd in commands(args, out).items():
        log = open(out / ('%s.log' % name.split(',')[0].replace(' ', '_')), 'w')
        procs[name] = (subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env),
                       log, time.monotonic())
    dirs = {'in-process': out / 'in_process', 'graph, one process': out / 'graph'}
    wall, seen = {}, {name: [] for name in procs}
    while len(wall) < len(procs):
        for name, (proc, log, t0) in procs.items():
            if name in wall:
                continue
            mark = _log_written(dirs[name], seen[name])
            if mark is not None:
                seen[name].append(mark)
            if proc.poll() is not None:
                wall[name] = time.monotonic() - t0
                log.close()
                if proc.returncode != 0:
                    print('%s failed (exit %d): %s' % (name, proc.returncode, log.name),
                          file=sys.stderr)
                    return 1
        time.sleep(1.0)
    print('%s %s %s seed %d, E = %d%s, one run per core, both at once (%s)' % (
        args.task, args.tool, args.method, args.seed, args.episodes,
        ', from episode %d (%s)' % (start[0], args.resume_from)
        if args.resume_from else '', os.uname().machine))
    print('steps/s: over the whole wall time (start-up included), and from the first '
          'checkpoint to the last write of the episode log (start-up left out)')
    print('| set-up | wall s | episodes | steps | steps/s | ratio | steps/s, after start-up '
          '| ratio |')
    print('|---|---|---|---|---|---|---|---|')
    rate, steady = {}, {}
    for name, run in dirs.items():
        episodes, steps = _episodes(run)
        episodes, steps = episodes - start[0], steps - start[1]
        rate[name] = steps / wall[name]
        marks = seen[name]
        steady[name] = ((marks[-1][1] - marks[0][1]) / (marks[-1][0] - marks[0][0])
                        if len(marks) > 1 and marks[-1][0] > marks[0][0] else float('nan'))
        print('| %s | %.0f | %d | %d | %.1f | %.2f | %.1f | %.2f |' % (
            name, wall[name], episodes, steps, rate[name], rate[name] / rate['in-process'],
            steady[name], steady[name] / steady['in-process']))
    return 0


if __name__ == '__main__':
    sys.exit(main())
