"""The safety envelope and the checked arm, against the ur_rtde fake."""

import math

from lifespan_sim.hardware.arm import RobotFault, UrArm
from lifespan_sim.hardware.envelope import EnvelopeError, rotation_angle, SafetyEnvelope
from lifespan_sim.hardware.fake_rtde import FakeUr
import numpy as np
import pytest

N = 100_000
DOWN = (math.pi, 0.0, 0.0)


def arm(**faults):
    fake = FakeUr(pose=(0.3, 0.0, 0.3) + DOWN)
    for k, v in faults.items():
        setattr(fake, k, v)
    return fake, UrArm(fake.control(), fake.receive(), SafetyEnvelope())


def test_random_and_nan_targets_never_leave_the_envelope():
    """10^5 targets, 5% with a NaN: nothing outside the box, too fast or too turned is sent."""
    env = SafetyEnvelope()
    fake, a = arm()
    rng = np.random.default_rng(0)
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    accepted = refused = 0
    for i in range(N):
        start = fake.pose.copy()
        target = start.copy()
        target[:3] = rng.uniform(lo - 0.3, hi + 0.3) if i % 2 else \
            start[:3] + rng.normal(0, 0.03, 3)
        target[3:] = np.asarray(DOWN) + rng.normal(0, 0.3, 3)
        if rng.random() < 0.05:
            target[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf])
        duration = rng.uniform(0.0, 0.6)
        n = len(fake.commands)
        try:
            a.move_to(target, duration)
            accepted += 1
            assert fake.commands[-1][0] == 'moveL'
            sent = np.asarray(fake.commands[-1][1])
            assert np.all(np.isfinite(sent))
            assert np.all(sent[:3] >= lo) and np.all(sent[:3] <= hi)
            assert np.linalg.norm(sent[:3] - start[:3]) / duration <= env.max_tcp_speed_m_s
            assert rotation_angle(start[3:], sent[3:]) <= env.max_rotation_rad
            assert fake.commands[-1][2] <= env.max_tcp_speed_m_s          # moveL speed
        except EnvelopeError:
            refused += 1
            assert len(fake.commands) == n                                 # nothing sent
    assert accepted > N // 10 and refused > N // 10


def test_a_protective_stop_fails_the_move_sends_nothing_and_is_not_unlocked():
    fake, a = arm()
    fake.protective_stop = True
    n = len(fake.commands)
    with pytest.raises(RobotFault, match='protective stop'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    assert len(fake.commands) == n and fake.protective_stop
    fake.emergency_stop = True
    with pytest.raises(RobotFault, match='emergency stop'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_a_stop_during_the_move_is_caught_from_the_return_value():
    fake, a = arm()
    control = fake.control()
    real = control.moveL

    def stop_then_move(*args):
        fake.protective_stop = True
        return real(*args)                  # returns False, as ur_rtde does
    control.moveL = stop_then_move
    a.control = control
    with pytest.raises(RobotFault, match='protective stop'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_a_nan_reading_and_a_lost_connection_are_faults():
    fake, a = arm()
    fake.nan_reading = True
    with pytest.raises(RobotFault, match='non-finite'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    assert not fake.moves()
    fake.nan_reading, fake.connected = False, False
    with pytest.raises(RobotFault, match='connection'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_a_force_over_the_limit_stops_the_arm():
    fake, a = arm(contact_force=(0.0, 0.0, 95.0, 0.0, 0.0, 0.0))
    with pytest.raises(RobotFault, match='max_tcp_force_n'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    names = [c[0] for c in fake.commands]
    assert names[-2:] == ['servoStop', 'stopScript']
    n = len(fake.moves())
    with pytest.raises(RobotFault):                       # still pressing: no further move
        a.move_to((0.34, 0.0, 0.3) + DOWN, 0.5)
    assert len(fake.moves()) == n


def test_stop_runs_stop_script_even_if_servo_stop_fails():
    fake, a = arm()
    fake.connected = False
    a.stop()                                              # no exception escapes
    fake.connected = True
    a.stop()
    assert [c[0] for c in fake.commands][-2:] == ['servoStop', 'stopScript']


def test_the_watchdog_is_set_and_kicked():
    fake, a = arm()
    assert fake.commands[0][0] == 'setWatchdog'
    a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    assert ('kickWatchdog',) in fake.commands


def test_envelope_files_are_validated(tmp_path):
    good = tmp_path / 'ok.yaml'
    good.write_text('max_tcp_speed_m_s: 0.1\nworkspace_low_m: [0.2, -0.2, 0.05]\n')
    env = SafetyEnvelope.from_yaml(good)
    assert env.max_tcp_speed_m_s == 0.1 and env.workspace_low_m == (0.2, -0.2, 0.05)
    for text, match in (('max_tcp_speed_m_s: 3.0\n', 'not a safety envelope'),
                        ('speed: 0.1\n', 'unknown'),
                        ('workspace_low_m: [1, 1, 1]\n', 'low < high'),
                        ('max_tcp_force_n: .nan\n', 'finite'),
                        ('- 1\n', 'mapping')):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(text)
        with pytest.raises(ValueError, match=match):
            SafetyEnvelope.from_yaml(bad)


def test_rotation_angle_against_rotation_matrices():
    from scipy.spatial.transform import Rotation
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = rng.normal(0, 1.5, 3), rng.normal(0, 1.5, 3)
        ref = (Rotation.from_rotvec(a).inv() * Rotation.from_rotvec(b)).magnitude()
        assert rotation_angle(a, b) == pytest.approx(ref, abs=1e-9)


def test_the_shipped_envelope_file_is_the_default():
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'safety_envelope.yaml'
    assert SafetyEnvelope.from_yaml(path) == SafetyEnvelope()
