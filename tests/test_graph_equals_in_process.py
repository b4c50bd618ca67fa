"""
The graph path gives the same RUL as the in-process path (sim README, to 1e-9).

One scripted strategy per task runs through sim_node's reset/step, its loads come back in
the step replies, and fea_node's estimate_rul evaluates them. The same strategy with the
same seed runs in-process: the gymnasium env, then the FEA on ``env.load_history()``.
"""

from graph_harness import Spinning
from lifespan_bringup_py.strategies import face_offsets
from lifespan_fea.fea_node import FeaNode
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, offset_policy
from lifespan_sim.sim_node import SimNode
import numpy as np
import pytest
from rclpy.parameter import Parameter

PRESS_PULL = DOOR_STRATEGIES['press, pull and lift']


def in_process(env, policy, model, seed):
    obs, _ = env.reset(seed=seed)
    for k in range(env.config.max_episode_steps):
        obs, _, terminated, truncated, _ = env.step(policy(k, obs))
        if terminated or truncated:
            break
    return k + 1, env.load_history(), estimate_rul(model, env.load_history()).rul


@pytest.mark.parametrize('task', ['object_moving', 'door_opening'])
def test_graph_and_in_process_rul_agree(ros_context, tmp_path_factory, task):
    cache = tmp_path_factory.mktemp('cache')
    model = ToolModel.from_id('tool1', cache_dir=cache)
    if task == 'object_moving':
        env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
        u = face_offsets(model.tool)[-0.7]
        policy = lambda k, obs: offset_policy(obs, u)             # noqa: E731
    else:
        env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'))
        policy = lambda k, obs: PRESS_PULL[k]                     # noqa: E731
    try:
        steps, history, rul = in_process(env, policy, model, seed=3)
    finally:
        env.close()

    g = Spinning(ros_context,
                 SimNode(context=ros_context, parameter_overrides=[
                     Parameter('task', value=task), Parameter('tool', value='tool1')]),
                 FeaNode(context=ros_context, parameter_overrides=[
                     Parameter('cache_dir', value=str(cache)),
                     Parameter('precompute_builtin', value=False)]))
    try:
        reset, step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
        estimate = g.client(EstimateRul, 'estimate_rul')
        obs = g.call(reset, ResetEpisode.Request(seed=3)).observation
        loads = []
        for k in range(steps):
            reply = g.call(step, StepEpisode.Request(
                action=[float(a) for a in policy(k, np.asarray(obs))]))
            assert reply.success, reply.message
            obs = reply.observation
            loads.extend(reply.loads)
        assert reply.terminated or reply.truncated          # the episode ended where it did
        answer = g.call(estimate, EstimateRul.Request(tool='tool1', history=loads))
    finally:
        g.close()
    assert answer.success, answer.message
    assert len(loads) == history.n_samples
    assert 0 < rul < 1e12
    assert answer.rul == pytest.approx(rul, rel=1e-9)
