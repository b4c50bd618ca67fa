"""A tool the damage ledger has broken: in the sim it touches nothing, and mending restores it."""

from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.scripted import push_at_offset
from lifespan_sim.sim_service import SimService
import numpy as np


def test_a_broken_tool_pushes_nothing_and_a_mended_one_pushes_again():
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
    service = SimService(env, seed=0)
    try:
        outcomes = []
        for broken in (False, True, False):
            service.tool_broken = broken
            ok, message, _ = service.reset(5)
            assert ok, message
            assert env.tool_broken is broken
            result = push_at_offset(env, 0.0, seed=5)
            history = result['history']
            peak = float(np.max(np.linalg.norm(history.force, axis=1))) \
                if len(history.force) else 0.0
            outcomes.append((result['success'], peak, history))
        (ok_a, peak_a, hist_a), (ok_b, peak_b, _), (ok_c, peak_c, hist_c) = outcomes
        assert ok_a and ok_c and not ok_b
        assert peak_a > 5.0 and peak_b == 0.0
        # Mending gives the intact tool back: the same episode, the same loads, bit for bit
        # (Bullet's default group and mask restored; the pair order it re-sorts is the same).
        assert peak_c == peak_a
        assert np.array_equal(hist_a.force, hist_c.force)
    finally:
        env.close()


def test_the_tool_state_is_set_only_when_it_changes():
    """Equal seeds give equal episodes while the tool stays intact (no filter call per reset)."""
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
    service = SimService(env, seed=0)
    calls = []
    real = env.robot.set_tool_broken
    env.robot.set_tool_broken = lambda broken: (calls.append(broken), real(broken))
    try:
        forces = []
        for _ in range(2):
            service.reset(3)
            forces.append(push_at_offset(env, 0.0, seed=3)['history'].force)
        assert calls == []
        assert np.array_equal(forces[0], forces[1])
        service.tool_broken = True
        service.reset(3)
        service.reset(3)
        assert calls == [True]
    finally:
        env.close()
