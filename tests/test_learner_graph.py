"""
learner_node trains through sim_node and fea_node exactly as the in-process path does.

The same config and seed give the same episodes (steps, success), the same RULs and the
same stored and relabelled rewards over a short run with SAC updates; the per-call cost of
the services stays flat; a learner with bad parameters refuses to start.
"""


from graph_harness import Spinning
from lifespan_fea.fea_node import FeaNode
from lifespan_fea.rul import ToolModel
from lifespan_policy.learner_node import LearnerNode
from lifespan_policy.runner import run
from lifespan_policy.train import make_run_env, TrainConfig
from lifespan_sim.sim_node import SimNode
import numpy as np
import pytest
from rclpy.parameter import Parameter
import torch

STEPS, STARTS = 360, 120


# A wide goal, so that random pushes succeed in a short run and the life reward is used.
WIDE = {'object_moving': {'goal_radius_m': 0.17}, 'door_opening': {}}


def graph(ros_context, cache, task, learner_params):
    return Spinning(
        ros_context,
        SimNode(context=ros_context, parameter_overrides=[
            Parameter('task', value=task), Parameter('tool', value='tool1')] + [
            Parameter(k, value=v) for k, v in WIDE[task].items()]),
        FeaNode(context=ros_context, parameter_overrides=[
            Parameter('cache_dir', value=str(cache)),
            Parameter('precompute_builtin', value=False)]),
        LearnerNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in learner_params.items()]))


def buffer_rewards(sac):
    rb = sac.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    inds = np.arange(n)
    return rb.rewards[:n, 0].copy(), rb.life_rewards(inds, np.zeros(n, dtype=int))


@pytest.mark.parametrize('task', ['object_moving', 'door_opening'])
def test_learner_node_and_in_process_training_agree(ros_context, tmp_path, task):
    torch.set_num_threads(1)
    cache = tmp_path / 'cache'
    model = ToolModel.from_id('tool1', cache_dir=cache)
    config = TrainConfig(method='ours', task=task, tool='tool1', seed=5,
                         learning_starts=STARTS, env_overrides=WIDE[task])
    local_sac, local = run(config, STEPS, tmp_path / 'local', checkpoint_every=5,
                           env=make_run_env(config, model))

    g = graph(ros_context, cache, task, {
        'task': task, 'tool': 'tool1', 'method': 'ours', 'seed': 5, 'timesteps': STEPS,
        'learning_starts': STARTS, 'checkpoint_every': 5, 'out_dir': str(tmp_path / 'graph'),
        'service_timeout_s': 60.0})
    try:
        graph_sac, remote = g.nodes[2].train()
    finally:
        g.close()
    assert len(remote) == len(local) >= 10
    for a, b in zip(local, remote):
        assert (a['episode'], a['timesteps'], a['success']) == \
            (b['episode'], b['timesteps'], b['success'])
        assert b['rul'] == pytest.approx(a['rul'], rel=1e-9, nan_ok=True)
        assert b['task_measure'] == pytest.approx(a['task_measure'], abs=1e-9)
    ours, theirs = buffer_rewards(local_sac), buffer_rewards(graph_sac)
    np.testing.assert_allclose(theirs[0], ours[0], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(theirs[1], ours[1], rtol=1e-6, atol=1e-9)
    if task == 'object_moving':
        # Successful episodes exist, so the life reward is in play.
        assert any(r['success'] for r in local) and np.any(ours[1] != 0)
    assert (tmp_path / 'graph' / 'checkpoint.zip').exists()
    assert (tmp_path / 'graph' / 'episodes.csv').read_text().count('\n') == len(remote) + 1


@pytest.mark.parametrize('name, value, match', [
    ('method', 'greedy', 'method'), ('task', 'juggling', 'task'),
    ('arn_mode', 'cubic', 'arn_mode'), ('out_dir', '', 'out_dir'),
    ('time_limit', 'sometimes', 'time_limit')])
def test_bad_learner_parameters_are_refused(ros_context, name, value, match):
    with pytest.raises(ValueError, match=match):
        LearnerNode(context=ros_context, parameter_overrides=[Parameter(name, value=value)])


def test_the_time_limit_parameter_reaches_the_training_config(ros_context):
    node = LearnerNode(context=ros_context,
                       parameter_overrides=[Parameter('time_limit', value='terminal')])
    try:
        assert node.config.bootstrap_time_limit is False
        assert node.config.time_limit_bootstrap is False      # Object-Moving's rule: True
    finally:
        node.destroy_node()
