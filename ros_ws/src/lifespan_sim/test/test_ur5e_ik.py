"""The closed-form UR5e inverse kinematics against the DH forward kinematics and Newton."""

import math

from lifespan_sim.ur5e import (analytic_ik, D, forward_kinematics, LIMIT_RAD, nearest_ik,
                               solve_ik)
import numpy as np
import pytest

TIP = np.eye(4)
TIP[2, 3] = 0.15                # the holder between flange and tool plate


def _wrapped(a):
    return np.angle(np.exp(1j * np.asarray(a)))


def test_every_solution_reaches_the_target_and_one_is_the_configuration():
    rng = np.random.default_rng(0)
    for _ in range(500):
        q = rng.uniform(-math.pi, math.pi, 6)
        target = forward_kinematics(q) @ TIP
        rows = analytic_ik(target, TIP)
        assert 1 <= len(rows) <= 8
        for row in rows:
            assert np.abs(forward_kinematics(row) @ TIP - target).max() < 1e-10
        assert np.abs(_wrapped(rows - q)).max(axis=1).min() < 1e-8


def test_along_a_path_it_gives_newtons_answer():
    """Way-points from a nearby configuration: the same branch as Newton, to its tolerance."""
    rng = np.random.default_rng(1)
    q = np.array([0.3, -1.4, -2.0, 2.3, -1.57, 0.3])
    for _ in range(300):
        q_next = q + rng.normal(scale=0.02, size=6)
        target = forward_kinematics(q_next) @ TIP
        newton, converged = solve_ik(target, q, TIP)
        closed = nearest_ik(target, q, TIP)
        assert converged and closed is not None
        # Newton stops at a 1e-7 pose error: its joints are within ~1e-6 rad of exact.
        assert np.abs(closed - newton).max() < 1e-5
        assert np.abs(closed - q_next).max() < 1e-8     # exact, and not a turn away
        q = closed


def test_unreachable_far_and_out_of_limits_give_none():
    # The wrist centre within d4 of the base axis: no UR5e configuration reaches it.
    target = np.eye(4)
    target[:3, :3] = np.diag([1.0, -1.0, -1.0])
    target[:3, 3] = (0.5 * D[3], 0.0, 0.3)
    assert len(analytic_ik(target)) == 0 and nearest_ik(target, np.zeros(6)) is None
    # Beyond the arm's reach.
    target[:3, 3] = (1.5, 0.0, 0.3)
    assert len(analytic_ik(target)) == 0
    # A reachable pose from a far rest pose is left to the caller (another branch).
    q = np.array([0.3, -1.4, -2.0, 2.3, -1.57, 0.3])
    target = forward_kinematics(q)
    assert nearest_ik(target, q + 1.0) is None
    assert nearest_ik(target, q + 1.0, max_move_rad=10.0) is not None
    # Limits: a solution whose only in-limit form is more than 0.5 rad away is refused.
    low = -np.asarray(LIMIT_RAD)
    high = np.asarray(LIMIT_RAD).copy()
    high[0] = q[0] - 0.1
    assert nearest_ik(target, q, limits=(low, high)) is None


@pytest.mark.parametrize('turns', [-1, 1])
def test_turns_are_unwrapped_towards_the_rest_pose(turns):
    q = np.array([0.3, -1.4, -2.0, 2.3, -1.57, 0.3]) + np.array([turns, 0, 0, turns, 0,
                                                                 turns]) * 2 * math.pi
    q = np.clip(q, -np.asarray(LIMIT_RAD), np.asarray(LIMIT_RAD))
    closed = nearest_ik(forward_kinematics(q), q)
    assert closed is not None and np.abs(closed - q).max() < 1e-8
