"""Door-Opening in pybullet: gymnasium API, determinism, latch, loads and strategies."""

import math

from lifespan_sim.door_opening import (DOOR_FIXED, DoorOpeningConfig, DoorOpeningEnv,
                                       DoorRandomization)
from lifespan_sim.scripted import DOOR_STRATEGIES, run_actions
import numpy as np
import pytest

PRESS_PULL = DOOR_STRATEGIES['press, pull and lift']


@pytest.fixture
def env():
    e = DoorOpeningEnv(DoorOpeningConfig(randomization=DOOR_FIXED))
    yield e
    e.close()


def test_ready_pose_is_the_observation_origin(env):
    obs, _ = env.reset(seed=0)
    assert obs[0] == pytest.approx(0.0, abs=1e-3)      # rotation from the ready pose
    assert np.allclose(obs[3:], 0.0, atol=1e-6)        # handle up, door shut
    # The tool frame is where the ready pose puts it: the lever 1 mm off two faces.
    pos, _ = env.robot.tool_pose()
    assert np.allclose(pos, env._ready_position(), atol=2e-3)


def test_the_latch_holds_the_door_until_the_handle_is_pressed(env):
    env.reset(seed=0)
    for _ in range(2):
        obs, reward, terminated, _, info = env.step([0.0, -0.2, 0.0])   # pull, no press
        if terminated:
            break
    assert obs[4] < 0.01 and obs[3] < env.config.unlatch_rad and reward < 0.02
    # The latch, not the door's spring (about 0.03 N m here), takes the pull, until the
    # robot's force limit stops the arm (80 N, lifespan_sim.sim_envelope).
    assert info['envelope_stop'].startswith('protective stop')
    assert env.last_peak_force_n > 80.0
    loads = info['loads']
    assert loads.force[:, 1].max() > 50.0                 # the lever on the tool, +y


def test_press_pull_opens_to_30_degrees_with_loads_in_the_plate(env):
    run = run_actions(env, PRESS_PULL, seed=0)
    obs = run['observations']
    assert run['success'] and obs[-1, 4] >= math.radians(30.0)
    assert obs[:, 3].max() > env.config.unlatch_rad            # pressed past the latch
    h = run['history']
    assert h.n_samples == run['steps'] * env.config.substeps and len(h.force) > 0
    # Points on the tool (within the FEA's 2 mm tolerance) and inside the plate's thickness.
    from shapely.geometry import Point
    solid = env.tool.solid
    assert max(solid.distance(Point(p[0], p[1])) for p in h.point) <= 0.002
    assert np.all(np.abs(h.point[:, 2]) <= 0.5 * 0.006 + 1e-3)
    # Loads are modest (the springs, the door's inertia) and mostly in the plate's plane.
    magnitude = np.linalg.norm(h.force, axis=1)
    assert np.median(magnitude) < 30.0
    in_plane = np.linalg.norm(h.force[:, :2], axis=1).sum() / magnitude.sum()
    assert in_plane > 0.7


def test_same_seed_same_trajectory():
    runs = []
    for _ in range(2):
        e = DoorOpeningEnv()
        try:
            e.reset(seed=5)
            e.step([0.3, 0.2, -0.4])     # something else first: reset must undo it
            run = run_actions(e, PRESS_PULL, seed=9)
            runs.append((run['observations'], run['history'].force, e.params))
        finally:
            e.close()
    assert np.array_equal(runs[0][0], runs[1][0]) and runs[0][2] == runs[1][2]
    assert np.array_equal(runs[0][1], runs[1][1])


def test_with_nothing_randomized_every_seed_gives_the_same_episode_in_one_env():
    # The floor guard's filters are set before the env's first physics step: set at the
    # first reset instead, the first episode of an env (Tool1's hook) was not the others'.
    e = DoorOpeningEnv(DoorOpeningConfig(randomization=DOOR_FIXED))
    try:
        runs = [run_actions(e, DOOR_STRATEGIES['turn to press (hook)'], seed)
                for seed in range(3)]
    finally:
        e.close()
    for other in runs[1:]:
        assert np.array_equal(runs[0]['observations'], other['observations'])
        assert np.array_equal(runs[0]['history'].force, other['history'].force)


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match='tool4'):
        DoorOpeningConfig(tool='tool4')
    with pytest.raises(ValueError):
        DoorOpeningConfig(control_period_s=0.0)
    with pytest.raises(ValueError):
        DoorOpeningConfig(max_rot_rad=-1.0)
    with pytest.raises(ValueError):
        DoorRandomization(tool_friction=(0.4, 0.2))


@pytest.mark.parametrize('bonus', [True, False])
def test_the_success_step_counts_the_steps_left_unless_asked_not_to(bonus):
    env = DoorOpeningEnv(DoorOpeningConfig(success_bonus=bonus))
    try:
        env.reset(seed=0)
        for t, action in enumerate(DOOR_STRATEGIES['press, pull and lift'], start=1):
            obs, reward, terminated, truncated, info = env.step(action)
            per_step = obs[4] / env.config.target_angle_rad
            if terminated:
                break
            assert reward == pytest.approx(per_step)
        assert terminated and info['task_success'] and t < env.config.max_episode_steps
        left = 1 + env.config.max_episode_steps - t
        extra = env.config.success_extra                  # 2 by default, added once
        assert reward == pytest.approx(per_step * (left if bonus else 1) + extra)
    finally:
        env.close()
