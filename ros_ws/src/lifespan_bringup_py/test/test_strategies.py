"""
The sim README's strategy tables, pinned: each tool on its own.

The README (and docs/sim/strategies.md) state, for seed 0, that every scripted strategy
solves the task, that the best and the worst differ by at least 2x on every tool, and
which strategy is the worst on each tool.
"""

from lifespan_bringup_py.strategies import (compare_door_strategies, compare_offsets,
                                            OFFSET_FRACTIONS)
from lifespan_fea.rul import ToolModel
from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import DOOR_STRATEGIES, run_actions
import numpy as np
import pytest

#: The worst front-face contact per tool, as a fraction of the half-width (sim README).
WORST_PUSH = {'tool1': 0.7, 'tool2': -0.7, 'tool3': -0.7, 'tool4': -0.7}
#: The worst door strategy per tool (sim README: the hook on Tool1 and Tool3; on Tool2,
#: whose frame takes the hook's wedge well, turning while pulling).
WORST_DOOR = {'tool1': 'turn to press (hook)', 'tool2': 'press, then turn while pulling',
              'tool3': 'turn to press (hook)'}


def _results(env_cls, config_cls, compare, tool_id, fea_cache):
    """
    Run a task's strategies with ``tool_id``: ``{key: rul}``, all of them successful.

    Without the robot's safety envelope, as the tables were measured: what each strategy
    does to the tool, whatever force it takes (under the envelope the hook is stopped at
    124-126 N on Tool1, ``lifespan_sim/test/test_sim_envelope.py``).
    """
    env = env_cls(config_cls(tool=tool_id, envelope=False))
    try:
        result = compare(env, ToolModel.from_id(tool_id, cache_dir=fea_cache))
    finally:
        env.close()
    assert all(success for success, _, _ in result.values()), result
    ruls = {key: rul for key, (_, _, rul) in result.items()}
    assert all(np.isfinite(v) and v > 0 for v in ruls.values()), ruls
    return ruls


@pytest.mark.parametrize('tool_id', sorted(WORST_PUSH))
def test_object_moving_strategies_differ_on_each_tool(tool_id, fea_cache):
    ruls = list(_results(ObjectMovingEnv, ObjectMovingConfig, compare_offsets, tool_id,
                         fea_cache).values())
    assert max(ruls) / min(ruls) >= 2.0, (tool_id, ruls)
    assert OFFSET_FRACTIONS[int(np.argmin(ruls))] == WORST_PUSH[tool_id], (tool_id, ruls)


@pytest.mark.parametrize('tool_id', sorted(WORST_DOOR))
def test_door_strategies_differ_on_each_tool(tool_id, fea_cache):
    ruls = _results(DoorOpeningEnv, DoorOpeningConfig, compare_door_strategies, tool_id,
                    fea_cache)
    assert max(ruls.values()) / min(ruls.values()) >= 2.0, (tool_id, ruls)
    assert min(ruls, key=ruls.get) == WORST_DOOR[tool_id], (tool_id, ruls)


def test_window_average_is_the_mean_stress_over_each_window(fea_cache):
    """The FEA is linear: a window's merged sample gives the mean of its substeps' stress."""
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'))
    try:
        run_actions(env, DOOR_STRATEGIES['press, pull and lift'][:2], seed=0)
        model = ToolModel.from_id('tool1', cache_dir=fea_cache)
        raw = model.stress_history(env.load_history(), conditioned=False)     # (3, T, E)
        per_window = int(round(env.config.physics_hz / 30.0))           # 1/30 s = 8 substeps
        windowed = model.stress_history(env.load_history(window_s=1.0 / 30.0),
                                        conditioned=False)
        assert windowed.shape[1] == raw.shape[1] // per_window
        ref = raw.reshape(3, -1, per_window, raw.shape[2]).mean(axis=2)
        assert np.allclose(windowed, ref, rtol=1e-9, atol=1e-9 * np.abs(raw).max())
        # Zero or negative windows leave the history as it is.
        assert np.array_equal(env.load_history(0.0).force, env.load_history().force)
    finally:
        env.close()
