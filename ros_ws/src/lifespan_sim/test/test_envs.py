"""What both task environments must do: gymnasium API, misuse, rendering, randomization."""

import math

import gymnasium as gym
from gymnasium.utils.env_checker import check_env
from lifespan_sim.door_opening import DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingEnv
import numpy as np
import pytest

TASKS = [('lifespan/ObjectMoving-v0', ObjectMovingEnv, 2, 4),
         ('lifespan/DoorOpening-v0', DoorOpeningEnv, 3, 5)]
IDS = [t[0] for t in TASKS]


@pytest.mark.parametrize('env_id, cls, n_act, n_obs', TASKS, ids=IDS)
def test_gymnasium_check_env(env_id, cls, n_act, n_obs):
    e = cls()
    try:
        check_env(e, skip_render_check=True)
        assert e.action_space.shape == (n_act,) and e.observation_space.shape == (n_obs,)
    finally:
        e.close()


@pytest.mark.parametrize('env_id, cls, n_act, n_obs', TASKS, ids=IDS)
def test_registered_id_and_double_close(env_id, cls, n_act, n_obs):
    e = gym.make(env_id, tool='tool2')
    obs, _ = e.reset(seed=1)
    assert obs.shape == (n_obs,) and e.unwrapped.tool.name == 'tool2'
    e.step(e.action_space.sample())
    e.close()
    e.close()


@pytest.mark.parametrize('env_id, cls, n_act, n_obs', TASKS, ids=IDS)
def test_bad_actions_and_stepping_after_the_end(env_id, cls, n_act, n_obs):
    e = cls()
    try:
        e.reset(seed=0)
        with pytest.raises(ValueError):
            e.step([math.nan] + [0.0] * (n_act - 1))
        with pytest.raises(ValueError):
            e.step([0.0, math.inf] + [0.0] * (n_act - 2))
        with pytest.raises(ValueError):
            e.step([0.0] * (n_act + 1))
        for _ in range(e.config.max_episode_steps):
            _, _, term, trunc, _ = e.step([0.0] * n_act)
        assert trunc and not term
        with pytest.raises(RuntimeError):
            e.step([0.0] * n_act)
    finally:
        e.close()


@pytest.mark.parametrize('env_id, cls, n_act, n_obs', TASKS, ids=IDS)
def test_renders_headless(env_id, cls, n_act, n_obs):
    e = cls(render_mode='rgb_array')
    try:
        e.reset(seed=0)
        img = e.render()
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8 and img.std() > 5
    finally:
        e.close()
    e = cls()
    try:
        assert e.render() is None          # no render_mode: nothing drawn
    finally:
        e.close()


@pytest.mark.parametrize('env_id, cls, n_act, n_obs', TASKS, ids=IDS)
def test_randomization_is_seeded_and_in_range(env_id, cls, n_act, n_obs):
    e = cls()
    try:
        seen = [e.reset(seed=s)[1]['params'] for s in range(5)]
        again = e.reset(seed=3)[1]['params']
    finally:
        e.close()
    dr = e.config.randomization
    for p in seen:
        for name, value in p.items():
            lo, hi = getattr(dr, name)
            assert lo <= value <= hi, (name, value)
    for name in seen[0]:
        assert len({p[name] for p in seen}) == 5, name
    assert again == seen[3]


@pytest.mark.parametrize('bad', [(0.0, 0.4), (-0.1, 0.4), (0.4, 0.2), (0.2, math.inf),
                                 (math.nan, 0.3), ('a', 'b'), 0.3])
def test_randomization_ranges_must_be_positive(bad):
    """A zero or negative mass or friction (or a malformed range) is refused."""
    from lifespan_sim.door_opening import DoorRandomization
    from lifespan_sim.object_moving import Randomization
    for field in ('tool_friction', 'floor_friction', 'object_mass_kg'):
        with pytest.raises(ValueError, match=field):
            Randomization(**{field: bad})
    for field in ('tool_friction', 'spring_scale'):
        with pytest.raises(ValueError, match=field):
            DoorRandomization(**{field: bad})


def test_building_an_env_keeps_standard_output_clean():
    """Keep stdout clean: pybullet prints argv[0]= at connect, nothing of it may show."""
    import subprocess
    import sys
    code = ('from lifespan_sim.object_moving import ObjectMovingEnv\n'
            'from lifespan_sim.door_opening import DoorOpeningEnv\n'
            'for cls in (ObjectMovingEnv, DoorOpeningEnv):\n'
            '    e = cls(); e.reset(seed=0); e.close()\n'
            "print('clean')\n")
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout == 'clean\n', out.stdout
