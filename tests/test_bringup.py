"""
lifespan-bringup: configs checked before start, both modes, signals, and a node that dies.

The whole graph runs for real: sim_node, fea_node and learner_node / policy_node on one
executor (one thread; a pool with hardware_node), or each as its installed executable. A
tiny training writes a checkpoint whose episodes have RULs from fea_node's replies;
policy_node then runs that checkpoint through a second graph. A node destroyed (one
process) or SIGKILLed (processes) makes the orchestrator stop the rest and return 1 naming
the node.
"""

import csv
import json
import math
import os
import pathlib
import signal
import subprocess
import threading
import time

from lifespan_bringup_py import graph_config, orchestrator
from lifespan_bringup_py.bringup import shipped_configs
from lifespan_bringup_py.graph_config import ConfigError
from project_paths import ROOT
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor

BRINGUP = [str(ROOT / 'env' / 'ros2-run'), 'lifespan_bringup_py', 'lifespan-bringup']


@pytest.fixture(scope='module')
def schemas():
    return orchestrator.declared_parameters(graph_config.KINDS)


def _graph(data, schemas, **kw):
    config = graph_config.from_mapping(data, 'test.yaml', **kw)
    return config, orchestrator.check_parameters(config, schemas)


def _train_data(out_dir, ns, timesteps=240):
    return {'graph': 'tiny', 'namespace': ns, 'task': 'object_moving', 'tool': 'tool1',
            'nodes': {'sim_node': {}, 'fea_node': {'precompute_builtin': False},
                      'learner_node': {'method': 'ours', 'timesteps': timesteps,
                                       'learning_starts': 60, 'checkpoint_every': 4,
                                       'out_dir': str(out_dir)}}}


@pytest.mark.parametrize('data, match', [
    ({'graph': 'g', 'nodes': {'robot_node': {}}}, "unknown node 'robot_node'"),
    ({'graph': 'g', 'nodes': {'sim_node': {'physics_hzz': 240.0}}},
     "sim_node has no parameter 'physics_hzz'"),
    ({'graph': 'g', 'nodes': {'sim_node': {'physics_hz': 'fast'}}},
     'physics_hz must be a number'),
    ({'graph': 'g', 'nodes': {'sim_node': {'physics_hz': 5}}}, r'must be in \[60, 2000\]'),
    ({'graph': 'g', 'nodes': {'fea_node': {'rul_cap': True}}}, 'rul_cap must be a number'),
    ({'graph': 'g', 'nodes': {'learner_node': {'timesteps': 0}, 'sim_node': {},
                              'fea_node': {}}}, 'timesteps must be in'),
    ({'graph': 'g', 'nodes': {'sim_node': {}, 'learner_node': {}}}, 'needs fea_node'),
    ({'graph': 'g', 'nodes': {'fea_node': {}, 'learner_node': {}}}, 'needs a robot node'),
    ({'graph': 'g', 'nodes': {'sim_node': {}, 'hardware_node': {}}}, 'one robot node'),
    ({'graph': 'g', 'nodes': {'sim_node': {}, 'policy_node': {'estimate_rul': False}}},
     'policy_node needs a checkpoint'),
    ({'graph': 'g', 'nodes': {'sim_node': {}, 'fea_node': {},
                              'policy_node': {'checkpoint': '/no/such.zip'}}},
     'policy_node.checkpoint: no file /no/such.zip'),
    ({'graph': 'g', 'tool': 'my_tool.yaml', 'nodes': {'fea_node': {}}}, 'no tool file'),
    ({'graph': 'g', 'nodes': {'sim_node': {}}, 'mode': 'threads'}, 'mode must be one of'),
    ({'graph': 'g', 'nodes': {'sim_node': {}}, 'namespace': '9lives'}, 'not a ROS namespace'),
    ({'graph': 'g', 'nodes': {'sim_node': {}}, 'node': {}}, 'unknown key node'),
    ({'nodes': {'sim_node': {}}}, 'graph must be a non-empty name'),
    ({'graph': 'g', 'nodes': {}}, 'nodes must map'),
])
def test_bad_configs_are_refused_with_the_reason(schemas, data, match):
    with pytest.raises(ConfigError, match=match):
        _graph(data, schemas)


def test_shared_task_and_tool_reach_the_nodes_that_declare_them(schemas):
    config, params = _graph({'graph': 'g', 'task': 'door_opening', 'tool': 'tool2',
                             'nodes': {'sim_node': {'physics_hz': 480}, 'fea_node': {},
                                       'learner_node': {'tool': 'tool2'}}}, schemas)
    assert params['sim_node'] == {'physics_hz': 480.0, 'task': 'door_opening',
                                  'tool': 'tool2'}
    assert isinstance(params['sim_node']['physics_hz'], float)      # 480 taken as a number
    assert params['fea_node'] == {'tool': 'tool2'}                  # fea_node has no task
    assert config.servers == ('sim_node', 'fea_node') and config.worker == 'learner_node'


def test_every_shipped_config_checks(schemas, tmp_path):
    checkpoint = tmp_path / 'checkpoint.zip'
    checkpoint.write_bytes(b'')         # the check needs the file; it is not loaded
    names = sorted(p.stem for p in shipped_configs().glob('*.yaml'))
    assert {'train_object_moving', 'train_door_opening', 'evaluate', 'deploy_policy',
            'hardware_trial'} <= set(names)
    for name in names:
        sets = ['policy_node.checkpoint=%s' % checkpoint] if name in (
            'evaluate', 'deploy_policy') else []
        config = graph_config.load(shipped_configs() / ('%s.yaml' % name), sets)
        orchestrator.check_parameters(config, schemas)


def test_the_training_graphs_prepare_their_own_tool_only(schemas):
    """Six built-in tools prepared beside a training run cost it minutes on a fresh cache."""
    for name in ('train_object_moving', 'train_door_opening'):
        config = graph_config.load(shipped_configs() / ('%s.yaml' % name), [])
        params = orchestrator.check_parameters(config, schemas)
        assert params['fea_node']['precompute_builtin'] is False, name
        assert params['fea_node']['tool'] == params['sim_node']['tool'], name


@pytest.mark.parametrize('robot, expected', [
    ('sim_node', SingleThreadedExecutor), ('hardware_node', MultiThreadedExecutor)])
def test_one_process_graphs_spin_one_thread_unless_a_node_blocks_for_a_move(robot, expected):
    """A hardware move holds its callback; the sim's lockstep calls need no pool."""
    config = graph_config.from_mapping(
        {'graph': 'g', 'task': 'object_moving', 'tool': 'tool1',
         'nodes': {robot: {}, 'fea_node': {}, 'policy_node': {}}}, 'test.yaml')
    context = Context()
    rclpy.init(context=context)
    try:
        executor = orchestrator.executor_for(config, context)
        assert type(executor) is expected
        executor.shutdown()
    finally:
        rclpy.try_shutdown(context=context)


def test_the_cli_refuses_a_bad_config_with_exit_2(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('graph: g\nnodes:\n  sim_node: {physics_hzz: 1}\n')
    proc = subprocess.run(BRINGUP + [str(bad)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "sim_node has no parameter 'physics_hzz'" in proc.stderr


def test_train_then_run_the_checkpoint_in_one_process(schemas, tmp_path):
    out = tmp_path / 'run'
    config, params = _graph(_train_data(out, 'bt_train'), schemas)
    lines = []
    assert orchestrator.Graph(config, params, log=lines.append).run() == 0
    assert any('learner_node done' in line for line in lines)
    assert (out / 'checkpoint.zip').is_file()
    with open(out / 'episodes.csv') as fh:
        rows = list(csv.DictReader(fh))
    assert int(rows[-1]['timesteps']) >= 240
    ruls = [float(r['rul']) for r in rows]
    assert all(math.isfinite(r) and r > 0 for r in ruls)   # every episode got an FEA reply

    result = tmp_path / 'executions.json'
    config, params = _graph({'graph': 'eval', 'namespace': 'bt_eval', 'nodes': {
        'sim_node': {}, 'fea_node': {'precompute_builtin': False},
        'policy_node': {'checkpoint': str(out / 'checkpoint.zip'), 'executions': 3,
                        'output': str(result)}}}, schemas)
    assert orchestrator.Graph(config, params, log=lines.append).run() == 0
    saved = json.loads(result.read_text())
    assert saved['task'] == 'object_moving' and saved['tool'] == 'tool1'
    assert len(saved['rows']) == 3
    assert all(math.isfinite(r['rul']) for r in saved['rows'])


def test_train_in_processes_mode(schemas, tmp_path):
    out = tmp_path / 'run'
    config, params = _graph(_train_data(out, 'bt_proc', timesteps=120), schemas,
                            mode='processes')
    lines = []
    assert orchestrator.Graph(config, params, log=lines.append).run() == 0, lines
    with open(out / 'episodes.csv') as fh:
        assert int(list(csv.DictReader(fh))[-1]['timesteps']) >= 120


def _serve(schemas, mode, ns):
    config, params = _graph({'graph': 'serve', 'namespace': ns, 'nodes': {
        'sim_node': {}, 'fea_node': {'precompute_builtin': False}}}, schemas, mode=mode)
    lines = []
    graph = orchestrator.Graph(config, params, log=lines.append)
    result = {}
    thread = threading.Thread(target=lambda: result.setdefault('rc', graph.run()),
                              daemon=True)
    thread.start()
    assert graph.started.wait(60.0), lines
    return graph, thread, result, lines


def test_a_destroyed_node_stops_the_graph_with_exit_1_one_process(schemas):
    graph, thread, result, lines = _serve(schemas, 'one_process', 'bt_kill1')
    graph.nodes['fea_node'].destroy_node()
    thread.join(timeout=10.0)
    assert not thread.is_alive()
    assert result['rc'] == 1
    assert any('fea_node is gone from the graph' in line for line in lines), lines


def test_a_killed_node_stops_the_graph_with_exit_1_processes(schemas):
    graph, thread, result, lines = _serve(schemas, 'processes', 'bt_kill2')
    sim = graph.procs['sim_node']
    os.kill(graph.procs['fea_node'].pid, signal.SIGKILL)
    t0 = time.monotonic()
    thread.join(timeout=10.0)
    assert not thread.is_alive()
    assert time.monotonic() - t0 < orchestrator.STOP_S + 1.0
    assert result['rc'] == 1
    assert any('fea_node' in line and 'killed by signal 9' in line for line in lines), lines
    assert sim.poll() is not None           # the rest was stopped too


@pytest.mark.parametrize('mode', ['one_process', 'processes'])
def test_sigint_stops_a_training_graph_within_5_s(tmp_path, mode):
    """The console script, stopped mid-training: exit 0 in < 5 s, then it resumes."""
    out = tmp_path / 'run'
    config = tmp_path / 'train.yaml'
    import yaml
    config.write_text(yaml.safe_dump(dict(_train_data(out, 'bt_sig_%s' % mode[0]),
                                          mode=mode)))
    cmd = BRINGUP + [str(config), '--set', 'learner_node.timesteps=100000', '--set',
                     'learner_node.resume=true']
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120.0
    while not (out / 'episodes.csv').exists():     # training has checkpointed once
        assert proc.poll() is None and time.monotonic() < deadline
        time.sleep(0.2)
    t0 = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stderr = proc.communicate(timeout=30)[1]
    assert time.monotonic() - t0 < 5.0
    assert proc.returncode == 0, stderr
    assert 'stopping on request' in stderr
    if mode == 'processes':     # no node left behind
        leftovers = subprocess.run(['pgrep', '-f', 'bt_sig_p'], capture_output=True)
        assert leftovers.returncode == 1, leftovers.stdout
    with open(out / 'episodes.csv') as fh:
        saved = int(list(csv.DictReader(fh))[-1]['timesteps'])
    resumed = subprocess.run(cmd[:-4] + ['--set', 'learner_node.timesteps=%d' % (saved + 40),
                                         '--set', 'learner_node.resume=true'],
                             capture_output=True, text=True, timeout=180)
    assert resumed.returncode == 0, resumed.stderr
    assert 'resumed at %d timesteps' % saved in resumed.stderr


def test_the_shipped_configs_folder_is_installed():
    assert pathlib.Path(shipped_configs()).is_dir()
    assert 'install' in str(shipped_configs())
