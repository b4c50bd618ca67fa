"""
policy_node runs a trained checkpoint through sim_node and fea_node like the evaluation.

Its executions equal the in-process evaluation of the same checkpoint with the same seed;
bad parameters are refused with a reason.
"""

import json

from graph_harness import Spinning
from lifespan_fea.fea_node import FeaNode
from lifespan_fea.rul import ToolModel
from lifespan_policy.evaluate import evaluate_run
from lifespan_policy.policy_node import PolicyNode
from lifespan_policy.runner import run
from lifespan_policy.train import make_run_env, TrainConfig
from lifespan_sim.sim_node import SimNode
import pytest
from rclpy.parameter import Parameter


@pytest.fixture(scope='module')
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp('run')
    cache = tmp_path_factory.mktemp('cache')
    model = ToolModel.from_id('tool1', cache_dir=cache)
    config = TrainConfig(method='ours', tool='tool1', seed=1, learning_starts=50)
    run(config, 120, out, checkpoint_every=5, env=make_run_env(config, model))
    return out, cache, model


def test_policy_node_executions_equal_the_in_process_evaluation(ros_context, tmp_path,
                                                                trained):
    run_dir, cache, model = trained
    local = evaluate_run(run_dir, trials=3, seed=77, model=model)
    g = Spinning(ros_context,
                 SimNode(context=ros_context, parameter_overrides=[
                     Parameter('task', value='object_moving'), Parameter('tool', value='tool1')]),
                 FeaNode(context=ros_context, parameter_overrides=[
                     Parameter('cache_dir', value=str(cache)),
                     Parameter('precompute_builtin', value=False)]),
                 PolicyNode(context=ros_context, parameter_overrides=[
                     Parameter('checkpoint', value=str(run_dir / 'checkpoint.zip')),
                     Parameter('executions', value=3), Parameter('seed', value=77),
                     Parameter('output', value=str(tmp_path / 'runs.json'))]))
    try:
        rows, summary = g.nodes[2].execute()
    finally:
        g.close()
    assert g.nodes[2].p['task'] == 'object_moving' and g.nodes[2].p['tool'] == 'tool1'
    assert len(rows) == 3
    for a, b in zip(local['trials'], rows):
        assert (a['episode_seed'], a['steps'], a['success']) == \
            (b['episode_seed'], b['steps'], b['success'])
        assert b['rul'] == pytest.approx(a['rul'], rel=1e-9)
        assert b['task_measure'] == pytest.approx(a['task_measure'], abs=1e-9)
    saved = json.loads((tmp_path / 'runs.json').read_text())
    assert saved['summary'] == summary and len(saved['rows']) == 3


def test_bad_policy_parameters_are_refused(ros_context, tmp_path, trained):
    run_dir = trained[0]
    good = str(run_dir / 'checkpoint.zip')
    idle = PolicyNode(context=ros_context)          # no checkpoint: it idles, and says why
    try:
        assert idle.sac is None
        with pytest.raises(ValueError, match='no checkpoint'):
            idle.execute()
    finally:
        idle.destroy_node()
    with pytest.raises(ValueError, match='cannot read'):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter('checkpoint', value=str(tmp_path / 'missing.zip'))])
    forged = tmp_path / 'forged.zip'
    data = bytearray((run_dir / 'checkpoint.zip').read_bytes())
    data[len(data) // 3] ^= 0xFF
    forged.write_bytes(bytes(data))
    with pytest.raises(ValueError):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter('checkpoint', value=str(forged))])
    with pytest.raises(ValueError, match='door_opening has 5 and 3'):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter('checkpoint', value=good), Parameter('task', value='door_opening')])
    with pytest.raises(Exception, match='executions'):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter('checkpoint', value=good), Parameter('executions', value=0)])
    # A run that saw t / T (--observe-time) needs an observation the graph does not carry.
    timed = tmp_path / 'timed'
    run(TrainConfig(method='baseline', tool='tool1', observe_time=True, learning_starts=10),
        20, timed, checkpoint_every=5)
    with pytest.raises(ValueError, match='takes 5 observations and gives 2 actions; task '
                                         'object_moving has 4 and 2'):
        PolicyNode(context=ros_context, parameter_overrides=[
            Parameter('checkpoint', value=str(timed / 'checkpoint.zip'))])
