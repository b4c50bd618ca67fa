"""The graph adapter against the in-process envs, with a transport over the real env."""

import math

from lifespan_policy.graph_env import GraphTaskEnv, spaces, StepResult, TransportError
from lifespan_policy.wrappers import LifespanInfo
from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv
import numpy as np
import pytest


class EnvTransport:
    """A transport that answers from an in-process env (what sim_node's core does)."""

    def __init__(self, env, fail_at_step=None):
        self.env, self.fail_at_step, self.steps = env, fail_at_step, 0

    def reset(self, seed):
        return self.env.reset(seed=seed)[0]

    def step(self, action):
        self.steps += 1
        if self.steps == self.fail_at_step:
            raise TransportError('no reply from step within 1 s')
        obs, r, term, trunc, info = self.env.step(np.asarray(action, float))
        return StepResult(obs, r, term, trunc, info['task_success'], info['loads'],
                          info['ee_wrench'])


@pytest.mark.parametrize('task, cls', [('object_moving', ObjectMovingEnv),
                                       ('door_opening', DoorOpeningEnv)])
def test_the_spaces_are_the_in_process_envs(task, cls):
    env = cls()
    try:
        graph = GraphTaskEnv(task, EnvTransport(env))
        assert graph.observation_space == env.observation_space
        assert graph.action_space == env.action_space
        assert spaces(task) == (env.observation_space.shape[0], env.action_space.shape[0])
    finally:
        env.close()


def test_an_episode_through_the_adapter_equals_the_env_itself():
    a, b = ObjectMovingEnv(), ObjectMovingEnv()
    try:
        seen = {'graph': [], 'local': []}

        def keep(key):
            return lambda history: seen[key].append(history) or 1.0
        graph = LifespanInfo(GraphTaskEnv('object_moving', EnvTransport(a)), keep('graph'))
        local = LifespanInfo(b, keep('local'))
        oa, _ = graph.reset(seed=3)
        ob, _ = local.reset(seed=3)
        assert np.array_equal(oa, ob)
        for _ in range(20):
            ra = graph.step(np.array([0.6, 0.3], np.float32))
            rb = local.step(np.array([0.6, 0.3], np.float32))
            assert np.array_equal(ra[0], rb[0]) and ra[1:4] == rb[1:4]
            if ra[2] or ra[3]:
                break
        assert ra[2] or ra[3]
        assert len(seen['graph']) == 1 and seen['graph'][0].n_samples > 0
        assert seen['graph'] == seen['local']
    finally:
        a.close()
        b.close()


def test_a_lost_step_ends_the_episode_and_its_rul_is_refused():
    env = ObjectMovingEnv()
    try:
        logs = []
        w = LifespanInfo(GraphTaskEnv('object_moving', EnvTransport(env, fail_at_step=2)),
                         lambda h: 1.0, logs.append)
        first, _ = w.reset(seed=0)
        good, *_ = w.step([1.0, 0.0])
        obs, reward, terminated, truncated, info = w.step([1.0, 0.0])
        assert truncated and not terminated and reward == 0.0
        assert np.array_equal(obs, good)
        assert 'no reply' in info['transport_error']
        assert math.isnan(info['rul']) and 'incomplete' in info['rul_error']
        assert w.rul_failures == 1 and 'episode 0' in logs[0]
    finally:
        env.close()


def test_an_observation_of_the_wrong_task_is_an_error():
    env = DoorOpeningEnv()
    try:
        graph = GraphTaskEnv('object_moving', EnvTransport(env))
        with pytest.raises(TransportError, match='same task'):
            graph.reset(seed=0)
    finally:
        env.close()
    with pytest.raises(ValueError, match='task'):
        GraphTaskEnv('juggling', None)
