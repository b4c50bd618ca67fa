"""The hardware reset/step core with the ur_rtde fake and a synthetic camera."""

import math

from lifespan_sim.hardware.arm import UrArm
from lifespan_sim.hardware.envelope import rotation_angle, SafetyEnvelope
from lifespan_sim.hardware.fake_rtde import FakeUr
from lifespan_sim.hardware.perception import TablePlane
from lifespan_sim.hardware.service import HardwareService
from lifespan_sim.hardware.synthetic import SyntheticTable
import numpy as np
import pytest


@pytest.fixture
def rig():
    fake = FakeUr(pose=(0.30, 0.10, 0.20, math.pi, 0.0, 0.0))
    table = SyntheticTable(object_xy=(0.44, 0.0))
    table.attach(fake)
    plane = TablePlane.calibrate(table.render(), table.board)
    service = HardwareService(UrArm(fake.control(), fake.receive()), table.source(), plane)
    return fake, table, service


def test_reset_goes_up_over_and_down_and_sees_the_object(rig):
    fake, table, service = rig
    ok, message, obs = service.reset()
    assert ok, message
    moves = fake.moves()
    assert [round(m[2], 3) for m in moves] == [0.15, 0.15, 0.03]
    assert np.allclose(moves[-1][:2], (0.16, 0.0))
    obj = np.array([0.16, 0.0]) - np.array(obs[:2])
    assert np.linalg.norm(obj - table.object_xy) < 2e-3
    assert np.allclose(np.array(obs[2:]), obj - (0.64, 0.02), atol=1e-6)


def test_a_straight_push_reaches_the_goal_with_every_command_inside_the_envelope(rig):
    fake, table, service = rig
    assert service.reset()[0]
    env = SafetyEnvelope()
    for t in range(20):
        reply = service.step([1.0, 0.1])
        assert reply.success, reply.message
        if reply.terminated or reply.truncated:
            break
    assert reply.terminated and reply.task_success and not reply.truncated
    assert np.linalg.norm(table.object_xy - (0.64, 0.02)) <= 0.05 + 2e-3
    assert reply.loads.n_samples == 0 and len(reply.wrench) == 6
    poses = [np.asarray(fake.pose)] + fake.moves()
    for m in fake.moves():
        assert np.all(m[:3] >= env.workspace_low_m) and np.all(m[:3] <= env.workspace_high_m)
        assert rotation_angle(m[3:], (math.pi, 0, 0)) < 1e-9
    assert len(poses) > 10
    assert not service.step([1.0, 0.0]).success                 # the episode has ended


def test_lost_tracking_stops_the_arm_and_ends_the_episode(rig):
    fake, table, service = rig
    assert service.reset()[0]
    table.hide_object = True
    reply = service.step([1.0, 0.0])
    assert not reply.success and 'tracking lost' in reply.message
    assert [c[0] for c in fake.commands][-2:] == ['servoStop', 'stopScript']
    assert 'no episode' in service.step([1.0, 0.0]).message


def test_a_protective_stop_fails_the_step_and_reset_until_the_operator_clears_it(rig):
    fake, table, service = rig
    assert service.reset()[0]
    fake.protective_stop = True
    reply = service.step([1.0, 0.0])
    assert not reply.success and 'protective stop' in reply.message
    ok, message, _ = service.reset()
    assert not ok and 'protective stop' in message
    fake.protective_stop = False                                  # the operator, on the pendant
    assert service.reset()[0]


def test_bad_actions_are_refused_and_nothing_is_sent(rig):
    fake, table, service = rig
    assert service.reset()[0]
    n = len(fake.moves())
    assert 'NaN' in service.step([float('nan'), 0.0]).message
    assert '2 values' in service.step([1.0]).message
    assert len(fake.moves()) == n
