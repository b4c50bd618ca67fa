"""The Door-Opening draft: what its scene already does (latch, springs, lever contact)."""

from lifespan_sim.door_opening import DoorOpeningEnv
import numpy as np
import pytest


def test_press_unlatches_and_pull_opens_the_door_part_way():
    env = DoorOpeningEnv()
    try:
        obs, _ = env.reset(seed=0)
        assert obs.shape == (5,) and np.allclose(obs[3:], 0.0, atol=1e-6)
        handle_max = door_max = 0.0
        contacts = 0
        for action in ([0, 0, -1], [0, 0, -1], [0, -1, 0], [0, -1, 0], [0, -1, 0]):
            obs, reward, _, _, info = env.step(action)
            handle_max, door_max = max(handle_max, obs[3]), max(door_max, obs[4])
            contacts += sum(len(s['points']) for s in info['loads'])
            assert reward == pytest.approx(obs[4] / env.config.target_angle_rad, rel=1e-5)
        assert handle_max > env.config.unlatch_rad      # pressed past the latch
        assert door_max > np.radians(10.0)              # and pulled open part way
        assert contacts > 0
    finally:
        env.close()
        env.close()
