"""The Door-Opening draft: what its scene already does (latch, springs, lever contact)."""

from lifespan_sim.door_opening import DoorOpeningEnv
import numpy as np
import pytest


def test_press_then_pull_and_lift_opens_the_door_to_30_degrees():
    env = DoorOpeningEnv()
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (5,) and np.allclose(obs[3:], 0.0, atol=1e-6)
        handle_max = door_max = 0.0
        contacts = 0
        done = False
        for action in [[0, 0, -1]] + [[0, -1, 0.3]] * 5:
            obs, reward, done, truncated, info = env.step(action)
            handle_max, door_max = max(handle_max, obs[3]), max(door_max, obs[4])
            contacts += sum(len(s['points']) for s in info['loads'])
            assert reward == pytest.approx(obs[4] / env.config.target_angle_rad, rel=1e-5)
            if done or truncated:
                break
        assert handle_max > env.config.unlatch_rad      # pressed past the latch
        assert done and info['task_success'] and door_max >= np.radians(30.0)
        assert contacts > 0
    finally:
        env.close()
        env.close()
