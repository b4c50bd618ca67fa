"""The wrapper that puts the tool life into the terminal info, and keeps bad data out."""

import math

from lifespan_policy.wrappers import LifespanInfo
from lifespan_sim.object_moving import ObjectMovingEnv
import numpy as np
import pytest


@pytest.fixture
def env():
    e = ObjectMovingEnv()
    yield e
    e.close()


def test_the_terminal_info_has_the_rul_the_torque_and_the_episode(env):
    seen = []

    def estimator(history):
        seen.append(history.n_samples)
        return 123.0
    w = LifespanInfo(env, estimator)
    w.reset(seed=0)
    for _ in range(20):
        obs, _, terminated, truncated, info = w.step([1.0, 0.0])
        if terminated or truncated:
            break
        assert 'rul' not in info
    assert info['rul'] == 123.0 and info['episode_id'] == 0
    assert seen == [env.load_history().n_samples]
    assert math.isfinite(info['torque']) and info['torque'] > 0


def test_a_refused_history_is_marked_not_dropped(env):
    def refuse(history):
        raise ValueError('1 contact point(s) off the tool')
    logs = []
    w = LifespanInfo(env, refuse, logs.append)
    w.reset(seed=0)
    done = False
    while not done:
        _, _, terminated, truncated, info = w.step([1.0, 0.0])
        done = terminated or truncated
    assert math.isnan(info['rul']) and 'off the tool' in info['rul_error']
    assert w.rul_failures == 1 and logs and 'episode 0' in logs[0]


def test_non_finite_data_ends_the_episode_and_is_never_returned(env, monkeypatch):
    logs = []
    w = LifespanInfo(env, lambda h: 1.0, logs.append)
    first, _ = w.reset(seed=0)
    good, *_ = w.step([1.0, 0.0])
    real = env._obs
    monkeypatch.setattr(env, '_obs', lambda: real() * np.nan)
    obs, reward, terminated, truncated, info = w.step([1.0, 0.0])
    assert truncated and not terminated and reward == 0.0
    assert np.array_equal(obs, good) and np.all(np.isfinite(obs))
    assert 'observation' in info['bad_data'] and 'episode 0' in info['bad_data']
    assert w.bad_data_events == 1 and len(logs) == 1


def test_the_elapsed_time_is_the_share_of_the_steps_taken(env):
    from gymnasium.utils.env_checker import check_env
    from lifespan_policy.wrappers import ElapsedTime
    w = ElapsedTime(env, env.config.max_episode_steps)
    check_env(w, skip_render_check=True)
    w = LifespanInfo(w, measure=lambda obs: float(np.linalg.norm(obs[2:4])))
    obs, _ = w.reset(seed=3)
    assert obs.shape == (5,) and obs[-1] == 0.0 and w.observation_space.contains(obs)
    shares, done = [], False
    while not done:
        obs, _, terminated, truncated, info = w.step([-1.0, 0.0])   # away: to the time limit
        shares.append(float(obs[-1]))
        done = terminated or truncated
    assert truncated and not terminated
    assert info['task_measure'] == pytest.approx(np.linalg.norm(obs[2:4]))
    assert shares == pytest.approx([t / 20 for t in range(1, 21)]) and shares[-1] == 1.0
    with pytest.raises(ValueError, match='max_steps'):
        ElapsedTime(env, 0)
