"""
lifespan-trial through sim_node and fea_node's ledger: counted executions, resumed.

A policy trained briefly runs 3 executions through sim_node, each recorded in fea_node's
damage ledger; the trial is then continued to 5 with the same log, and the numbering,
the ledger's accumulated damage and the report agree.
"""

import json
import subprocess
import sys

from graph_harness import Spinning
from lifespan_fea.fea_node import FeaNode
from lifespan_policy.runner import run
from lifespan_policy.train import TrainConfig
from lifespan_sim.sim_node import SimNode
from rclpy.parameter import Parameter


def trial(*args):
    return subprocess.run([sys.executable, '-m', 'lifespan_bringup_py.trial_runner'] +
                          [str(a) for a in args], capture_output=True, text=True, timeout=300)


def test_a_simulated_trial_is_counted_recorded_and_resumed(ros_context, tmp_path):
    run(TrainConfig(method='baseline', tool='tool1', seed=3, learning_starts=40), 80,
        tmp_path / 'run', checkpoint_every=5)
    ledger, log = tmp_path / 'ledger.json', tmp_path / 'trial.jsonl'
    g = Spinning(ros_context,
                 SimNode(context=ros_context),
                 FeaNode(context=ros_context, parameter_overrides=[
                     Parameter('cache_dir', value=str(tmp_path / 'cache')),
                     Parameter('precompute_builtin', value=False),
                     Parameter('ledger_path', value=str(ledger))]))
    try:
        common = ['--checkpoint', tmp_path / 'run' / 'checkpoint.zip', '--log', log,
                  '--record', '/fea_node/record_execution', '--failures-in-row', 100]
        first = trial(*common, '--max-executions', 3)
        assert first.returncode == 0, first.stderr
        second = trial(*common, '--max-executions', 5)
        assert second.returncode == 0, second.stderr
        assert 'resuming after execution 3' in second.stderr
    finally:
        g.close()
    lines = [json.loads(x) for x in log.read_text().splitlines()]
    rows = [x for x in lines if 'execution' in x]
    assert [r['execution'] for r in rows] == [1, 2, 3, 4, 5]
    assert lines[0]['trial']['tool'] == 'tool1' and lines[0]['trial']['method'] == 'baseline'
    assert [r['ledger_executions'] for r in rows] == [1, 2, 3, 4, 5]
    damage = [r['accumulated_damage'] for r in rows]
    assert all(b >= a >= 0 for a, b in zip(damage, damage[1:]))
    stops = [x['stopped'] for x in lines if 'stopped' in x]
    assert stops == ['max_executions (3) reached', 'max_executions (5) reached']
    table = trial('--report', log)
    assert '| object_moving | tool1 | baseline | 1 |' in table.stdout
