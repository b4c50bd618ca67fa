r"""
Trials to failure in the sim: ``lifespan-trial`` through ``sim_node`` and ``fea_node``.

Each trial starts its own graph (``serve_sim``: sim_node and fea_node with a fresh damage
ledger, on a DDS domain of its own, discovery on the host), with the notched tool, a
materials file from ``lifespan-fea calibrate`` and ``sim_node``'s ``tool_broken_topic``
set to fea_node's ``/fea_node/tool_broken``: once the ledger's damage reaches 1 the sim's
tool breaks, and the runner judges it broken by its own rule (task failures in a row), as
on the robot. Trial k runs on sim_node seed k (its own starts).

Steps (each resumes: a finished log is not run again, an unfinished one continues)::

    # 1. the anchor: 100 executions of the Object-Moving Tool1 baseline on the notched tool
    env/run.sh python scripts/studies/policy/sim_trials.py anchor \\
        --checkpoint out/main_job/runs/baseline/checkpoint.zip --out out/sim_trials
    # 2. calibrate a so that those executions' damage sums to 1 at the paper's 844
    env/ros2-run lifespan_fea lifespan-fea calibrate out/sim_trials/anchor.jsonl \\
        --broke-after 844 --name asa -o out/sim_trials/materials.yaml
    # 3. the trials, to failure or to --cap successful executions
    env/run.sh python scripts/studies/policy/sim_trials.py trials --name baseline \\
        --checkpoint out/main_job/runs/baseline/checkpoint.zip --trials 3 --cap 3000 \\
        --materials out/sim_trials/materials.yaml --out out/sim_trials
    # 4. L with its 90% interval, from 100 evaluation executions on the same tool
    env/run.sh python scripts/studies/policy/sim_trials.py predict --name baseline \\
        --checkpoint out/main_job/runs/baseline/checkpoint.zip \\
        --materials out/sim_trials/materials.yaml --out out/sim_trials
    # 5. the table
    env/run.sh python scripts/studies/policy/sim_trials.py report --out out/sim_trials

``--wrench`` runs the trials with ``loads_from: wrench`` and the F/T sensor's datasheet
noise (the ledger's loads rebuilt from the wrist, as on the robot).
"""

import argparse
import dataclasses
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[3]
RUN = [str(ROOT / 'env' / 'ros2-run')]


def graph_config(folder: pathlib.Path, task: str, tool: str, seed: int, materials: str,
                 wrench: bool) -> pathlib.Path:
    """Write the trial's serve_sim config; return its path."""
    sim = {'seed': seed, 'tool_broken_topic': '/fea_node/tool_broken'}
    if wrench:
        sim.update(loads_from='wrench', wrench_noise=True)
    # No warm-up: under a materials file of its own every built-in tool would be prepared
    # again, and the trial's first record waits behind it.
    fea = {'ledger_path': str(folder / 'ledger.json'), 'precompute_builtin': False}
    if materials:
        fea['materials_file'] = str(pathlib.Path(materials).resolve())
    lines = ['graph: serve_sim', 'mode: one_process', 'task: %s' % task, 'tool: %s' % tool,
             'nodes:', '  sim_node: %s' % json.dumps(sim), '  fea_node: %s' % json.dumps(fea)]
    path = folder / 'graph.yaml'
    path.write_text('\n'.join(lines) + '\n')
    return path


def start_graph(config: pathlib.Path, log: pathlib.Path):
    """Start the graph; return (process, its DDS domain) once its servers are ready."""
    out = open(log, 'w')
    proc = subprocess.Popen(RUN + ['lifespan_bringup_py', 'lifespan-bringup', str(config)],
                            stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline:
        text = log.read_text()
        m = re.search(r'DDS domain (\d+)', text)
        if m and re.search(r'\] serve_sim: .* ready', text):
            return proc, int(m.group(1))
        if proc.poll() is not None:
            raise RuntimeError('the graph stopped: %s' % text[-2000:])
        time.sleep(1.0)
    stop_graph(proc)
    raise RuntimeError('the graph did not get ready in 300 s')


def stop_graph(proc) -> None:
    """SIGINT the graph, then kill it if it lingers."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def run_trial(folder: pathlib.Path, checkpoint: str, task: str, tool: str, seed: int,
              materials: str, cap: int, wrench: bool) -> dict:
    """Run (or resume) one trial in ``folder``; return the runner's summary line."""
    folder.mkdir(parents=True, exist_ok=True)
    log = folder / 'trial.jsonl'
    if log.exists() and any('"broken"' in x for x in log.read_text().splitlines()):
        return {'log': str(log), 'skipped': 'finished'}
    proc, domain = start_graph(graph_config(folder, task, tool, seed, materials, wrench),
                               folder / 'graph.log')
    try:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        result = subprocess.run(
            RUN + ['lifespan_bringup_py', 'lifespan-trial', '--checkpoint', checkpoint,
                   '--log', str(log), '--tool', tool, '--record', '/fea_node/record_execution',
                   '--max-executions', str(cap), '--unattended', '--timeout-s', '600'],
            env=env, capture_output=True, text=True)
    finally:
        stop_graph(proc)
    (folder / 'trial.err').write_text(result.stderr)
    if result.returncode != 0:
        raise RuntimeError('lifespan-trial failed (%d): %s'
                           % (result.returncode, result.stderr[-2000:]))
    return {'log': str(log), 'summary': result.stdout.strip()}


def predict(checkpoint: str, task: str, tool: str, materials: str, episodes: int,
            cache: str) -> dict:
    """L and its 90% interval from ``episodes`` in-process executions on ``tool``."""
    from lifespan_fea.rul import FeaConfig, ToolModel
    from lifespan_policy.checkpoint import load_policy
    from lifespan_policy.tool_life import repeated_use_life
    from lifespan_sim.tasks import task_entry
    from lifespan_tools.tool import load_tool, MATERIALS_FILE
    from predict_real_robot import policy_damage_maps     # this script's folder
    entry = task_entry(task)
    env = entry.env_class()(dataclasses.replace(entry.config_class()(), tool=tool))
    model = ToolModel(load_tool(tool, pathlib.Path(materials) if materials else MATERIALS_FILE),
                      FeaConfig(), pathlib.Path(cache))
    sac, _ = load_policy(checkpoint)
    try:
        maps, wins, stops = policy_damage_maps(env, sac, model,
                                               range(70_000, 70_000 + episodes))
    finally:
        env.close()
    life = repeated_use_life(maps)
    return dict(life, success=wins / episodes, stopped=stops, episodes=episodes)


def trial_rows(folder: pathlib.Path):
    """
    Yield (series name, [summaries]) of every trial series under ``folder``.

    A log with executions the ledger refused (``ledger_error``: before the runner stopped
    on them) counts up to the last recorded one only.
    """
    from lifespan_bringup_py.trial import summary, TrialLog
    for series in sorted(p for p in folder.iterdir() if p.is_dir()):
        summaries = []
        for path in sorted(series.glob('trial_*/trial.jsonl')):
            log = TrialLog(path)
            refused = [i for i, r in enumerate(log.rows) if 'ledger_error' in r]
            if refused:
                log.rows, log.broken = log.rows[:refused[0]], ''
            summaries.append(summary(log))
        if summaries:
            yield series.name, summaries


def report(folder: pathlib.Path) -> str:
    """Return the study's table: executions to failure beside L's prediction."""
    lines = ['| policy | trials | successful executions to failure (mean ± sd) | each '
             '| L predicted (90% interval) | within the interval |', '|---|---|---|---|---|---|']
    for name, sums in trial_rows(folder):
        counts = [s['successful_executions'] for s in sums]
        broken = [bool(s['broken']) for s in sums]
        each = ', '.join('%d%s' % (c, '' if b else ' (not broken)')
                         for c, b in zip(counts, broken))
        pred_path = folder / (name.replace('_wrench', '') + '_predict.json')
        pred = json.loads(pred_path.read_text()) if pred_path.exists() else None
        if pred:
            low, high = pred['life_low'], pred['life_high']
            inside = sum(low <= c <= high for c, b in zip(counts, broken) if b)
            shown = '%.0f (%.0f-%.0f)' % (pred['life_executions'], low, high)
            within = '%d of %d broken' % (inside, sum(broken))
        else:
            shown, within = '–', '–'
        lines.append('| %s | %d | %.0f ± %.0f | %s | %s | %s |' % (
            name, len(sums), np.mean(counts), np.std(counts, ddof=1) if len(counts) > 1 else 0,
            each, shown, within))
    return '\n'.join(lines) + '\n'


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('step', choices=('anchor', 'trials', 'predict', 'report'))
    parser.add_argument('--checkpoint')
    parser.add_argument('--name', default='baseline', help='the series (folder) name')
    parser.add_argument('--task', default='object_moving')
    parser.add_argument('--tool', default='tool1_notched')
    parser.add_argument('--materials', default='', help='materials file (calibrated)')
    parser.add_argument('--trials', type=int, default=3)
    parser.add_argument('--first-seed', type=int, default=1)
    parser.add_argument('--cap', type=int, default=3000)
    parser.add_argument('--episodes', type=int, default=100)
    parser.add_argument('--wrench', action='store_true')
    parser.add_argument('--cache', default='out/fea_cache')
    parser.add_argument('--out', default='out/sim_trials')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.step == 'report':
        print(report(out))
        return 0
    if not args.checkpoint:
        parser.error('--checkpoint is needed')
    if args.step == 'anchor':
        folder = out / 'anchor'
        print(json.dumps(run_trial(folder, args.checkpoint, args.task, args.tool, 1000, '',
                                   args.episodes, False)))
        (out / 'anchor.jsonl').write_text((folder / 'trial.jsonl').read_text())
    elif args.step == 'predict':
        found = predict(args.checkpoint, args.task, args.tool, args.materials, args.episodes,
                        args.cache)
        (out / ('%s_predict.json' % args.name)).write_text(json.dumps(found, indent=1))
        print(json.dumps(found))
    else:
        series = out / (args.name + ('_wrench' if args.wrench else ''))
        for k in range(args.first_seed, args.first_seed + args.trials):
            print(json.dumps(run_trial(series / ('trial_%d' % k), args.checkpoint, args.task,
                                       args.tool, k, args.materials, args.cap, args.wrench)),
                  flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
