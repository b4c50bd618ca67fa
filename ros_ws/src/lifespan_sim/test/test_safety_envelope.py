"""The safety envelope and the monitored arm, against the model of ur_rtde (virtual clock)."""

import math

from lifespan_sim.hardware.arm import MotionFault, RobotFault, UrArm
from lifespan_sim.hardware.envelope import EnvelopeError, rotation_angle, SafetyEnvelope, \
    tilt_and_yaw
from lifespan_sim.hardware.fake_rtde import FakeUr
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

N = 100_000
DOWN = (math.pi, 0.0, 0.0)


def arm(keepalive=False, envelope=None, **faults):
    fake = FakeUr(pose=(0.3, 0.0, 0.3) + DOWN, real_time_factor=0.0)
    for k, v in faults.items():
        setattr(fake, k, v)
    env = envelope or SafetyEnvelope().around(DOWN)
    return fake, UrArm(fake.control(), fake.receive(), env, clock=fake.clock,
                       keepalive=keepalive)


def turned(rotvec, axis, angle):
    return (Rotation.from_rotvec(np.asarray(axis) * angle) * Rotation.from_rotvec(rotvec)) \
        .as_rotvec()


def test_tilt_and_yaw_against_rotation_composition():
    rng = np.random.default_rng(3)
    for _ in range(300):
        ref = Rotation.from_rotvec(rng.normal(0, 1.5, 3))
        tilt, yaw = rng.uniform(0, 1.2), rng.uniform(-2.5, 2.5)
        phi = rng.uniform(0, 2 * math.pi)
        swing = Rotation.from_rotvec(tilt * np.array([math.cos(phi), math.sin(phi), 0.0]))
        q = ref * swing * Rotation.from_rotvec([0.0, 0.0, yaw])
        got_tilt, got_yaw = tilt_and_yaw(ref.as_rotvec(), q.as_rotvec())
        assert got_tilt == pytest.approx(tilt, abs=1e-9)
        assert got_yaw == pytest.approx(yaw, abs=1e-9)
        # The tilt is the angle between the two tool axes.
        z0, z1 = ref.apply([0, 0, 1.0]), q.apply([0, 0, 1.0])
        assert got_tilt == pytest.approx(math.acos(np.clip(z0 @ z1, -1, 1)), abs=1e-7)


def test_fuzzed_targets_and_step_sequences_never_leave_the_envelope():
    """
    Fuzz 10^5 commands: random targets and sequences of small turns one way.

    5% of them have a non-finite value; every accepted one becomes the next start, as on
    the arm.
    """
    env = SafetyEnvelope().around(DOWN)
    rng = np.random.default_rng(0)
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    axis = np.array([1.0, 0.0, 0.0])
    start = np.array((0.3, 0.0, 0.3) + DOWN)
    accepted = refused = 0
    for i in range(N):
        target = start.copy()
        if i % 3 == 0:
            target[:3] = rng.uniform(lo - 0.3, hi + 0.3) if i % 2 else \
                start[:3] + rng.normal(0, 0.05, 3)
            target[3:] = turned(DOWN, rng.normal(0, 1, 3), rng.uniform(0, 0.8))
        else:                                   # the same small turn again and again
            if i % 30 == 1:
                axis = rng.normal(0, 1, 3)
                axis /= np.linalg.norm(axis)
            target[:3] = start[:3] + rng.normal(0, 0.01, 3)
            target[3:] = turned(start[3:], axis, rng.uniform(0.02, 0.45))
        if rng.random() < 0.05:
            target[rng.integers(6)] = rng.choice([np.nan, np.inf, -np.inf])
        duration = rng.uniform(0.0, 0.6)
        try:
            env.check_move(start, target, duration)
        except EnvelopeError:
            refused += 1
            continue
        accepted += 1
        assert np.all(np.isfinite(target))
        assert np.all(target[:3] >= lo) and np.all(target[:3] <= hi)
        assert np.linalg.norm(target[:3] - start[:3]) / duration <= env.max_tcp_speed_m_s
        assert rotation_angle(start[3:], target[3:]) <= env.max_rotation_rad
        tilt, yaw = tilt_and_yaw(DOWN, target[3:])
        assert tilt <= env.max_tilt_rad and abs(yaw) <= env.max_yaw_rad
        start = target
    assert accepted > N // 20 and refused > N // 5


def test_the_arm_itself_stays_inside_while_it_moves():
    """Moves through the fake: every controller cycle's pose lies in the box and envelope."""
    fake, a = arm()
    env = a.envelope
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    poses = []
    fake.observers.append(lambda pose: poses.append(np.array(pose)))
    rng = np.random.default_rng(5)
    for _ in range(150):
        pose = fake.pose
        target = np.concatenate([pose[:3] + rng.normal(0, 0.05, 3),
                                 turned(pose[3:], rng.normal(0, 1, 3), rng.uniform(0, 0.5))])
        try:
            a.move_to(target, rng.uniform(0.2, 0.6))
        except EnvelopeError:
            continue
    assert len(poses) > 1000
    for pose in poses:
        assert np.all(pose[:3] >= lo - 1e-9) and np.all(pose[:3] <= hi + 1e-9)
        tilt, yaw = tilt_and_yaw(DOWN, pose[3:])
        assert tilt <= env.max_tilt_rad + 1e-6 and abs(yaw) <= env.max_yaw_rad + 1e-6


def test_a_move_lasts_its_profile_and_kicks_the_watchdog():
    fake, a = arm()
    t0 = fake.t
    motion = a.move_to((0.33, 0.0, 0.3) + DOWN, 0.25)
    assert 0.2 <= fake.t - t0 <= 0.4
    assert np.allclose(fake.pose[:3], (0.33, 0.0, 0.3), atol=1e-6)
    assert len(motion.times) >= 0.2 * 100              # >= 100 Hz of samples
    assert fake.program_running                          # the 25 Hz watchdog never starved
    kicks = [c for c in fake.commands if c[0] == 'kickWatchdog']
    assert len(kicks) >= len(motion.times) - 1


def test_a_blocking_move_would_be_cut_by_the_watchdog():
    """The rule the old arm broke: a 1 s blocking moveL under a 2 Hz watchdog."""
    fake, _ = arm()
    control = fake.control()
    assert control.setWatchdog(2.0)
    assert control.moveL([0.3, 0.25, 0.3, *DOWN], 0.25, 1.2) is False
    assert not fake.program_running
    assert any(e[1] == 'program_stopped' and 'watchdog' in e[2] for e in fake.events)
    assert control.moveL([0.3, 0.0, 0.3, *DOWN], 0.25, 1.2) is False    # until reupload


def test_a_pause_between_moves_keeps_the_script_running():
    fake, a = arm(keepalive=False)
    a.move_to((0.33, 0.0, 0.3) + DOWN, 0.25)
    a.wait(1.0)                                          # the camera starting
    assert fake.program_running
    a.move_to((0.30, 0.0, 0.3) + DOWN, 0.25)
    fake.clock.sleep(1.0)                                # nobody kicks: the script stops
    assert not fake.program_running
    with pytest.raises(RobotFault, match='control script is not running'):
        a.move_to((0.33, 0.0, 0.3) + DOWN, 0.25)


def test_the_keepalive_thread_kicks_between_moves():
    import time
    fake, a = arm(keepalive=True)
    fake.clock.real_time_factor = 0.05
    deadline = time.monotonic() + 10.0
    while fake.t < 1.0 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert fake.t >= 1.0 and fake.program_running
    a.move_to((0.33, 0.0, 0.3) + DOWN, 0.25)
    a.close()


def test_a_force_overrun_during_a_move_stops_the_arm_within_a_tenth_of_a_second():
    fake, a = arm()
    onset = []

    def force(f):
        if f.pose[0] > 0.32:
            onset.append(f.t)
            return [0.0, 0.0, 95.0, 0.0, 0.0, 0.0]
        return [0.0] * 6
    fake.force_fn = force
    with pytest.raises(MotionFault, match='max_tcp_force_n') as info:
        a.move_to((0.36, 0.0, 0.3) + DOWN, 0.5)
    stopped = [e[0] for e in fake.events if e[1] == 'motion_end']
    assert stopped and stopped[-1] - onset[0] <= 0.1
    assert fake.pose[0] < 0.36 - 1e-3                   # stopped short of the target
    assert info.value.motion.peak_force_n == pytest.approx(95.0)
    assert ('stopL', 10.0, False) in fake.commands
    assert fake.program_running                          # stopL, not stopScript


def test_a_rotation_only_step_turns_at_an_angular_speed():
    fake, a = arm()
    target = np.concatenate([[0.3, 0.0, 0.3], turned(DOWN, [1.0, 0, 0], 0.3)])
    t0 = fake.t
    a.move_to(target, 0.5)
    assert fake.t - t0 <= 0.8
    sent = [c for c in fake.commands if c[0] == 'moveL'][-1]
    assert sent[2] >= 0.3 / 0.5                           # rad/s, not 1 mm/s


def test_the_orientation_envelope_stops_a_turn_in_small_steps():
    fake, a = arm()
    turns = 0
    with pytest.raises(EnvelopeError, match='turn|tilt'):
        for _ in range(10):
            pose = fake.pose
            a.move_to(np.concatenate([pose[:3], turned(pose[3:], [1.0, 0, 0], 0.3)]), 0.5)
            turns += 1
    assert 1 <= turns <= 2                               # max_tilt_rad 0.35


def test_a_protective_stop_fails_the_move_and_needs_the_operator_and_clear_fault():
    fake, a = arm()
    fake.trigger_protective_stop()
    n = len(fake.moves())
    with pytest.raises(RobotFault, match='protective stop'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    assert len(fake.moves()) == n
    with pytest.raises(RobotFault, match='protective stop'):
        a.clear_fault()                                  # not unlocked yet
    from lifespan_sim.hardware.fake_rtde import OperatorRefused
    with pytest.raises(OperatorRefused, match='5s'):
        fake.operator_clear()                            # too early
    fake.clock.sleep(5.0)
    fake.operator_clear()
    done = a.clear_fault()
    assert 're-uploaded' in done and fake.program_running
    a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_an_emergency_stop_needs_power_on_before_clear_fault():
    fake, a = arm()
    fake.trigger_emergency_stop()
    with pytest.raises(RobotFault, match='emergency stop'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    fake.emergency_stop = False                          # released, but still powered off
    with pytest.raises(RobotFault, match='robot mode 3'):
        a.clear_fault()
    fake.emergency_stop = True
    fake.operator_clear()
    a.clear_fault()
    a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_a_lost_link_is_a_fault_although_the_getters_go_on_answering():
    fake, a = arm()
    fake.lose_link()
    assert fake.receive().getActualTCPPose()             # stale, no exception
    with pytest.raises(RobotFault, match='connection'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    with pytest.raises(RobotFault, match='connection|connect'):
        a.clear_fault()                                  # the network is still down
    fake.restore_link()
    fake.clock.sleep(0.5)                                # the watchdog stopped the script
    done = a.clear_fault()
    assert 'reconnected' in done
    a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)


def test_a_stop_during_the_move_is_a_fault():
    fake, a = arm()
    fake.force_fn = lambda f: [0.0] * 6
    fake.observers.append(lambda pose: fake.trigger_protective_stop()
                          if pose[0] > 0.31 and not fake.protective_stop else None)
    with pytest.raises(MotionFault, match='protective stop|refused'):
        a.move_to((0.33, 0.0, 0.3) + DOWN, 0.5)


def test_a_nan_reading_is_a_fault_and_sends_no_move():
    fake, a = arm()
    fake.nan_reading = True
    with pytest.raises(RobotFault, match='non-finite'):
        a.move_to((0.32, 0.0, 0.3) + DOWN, 0.5)
    assert not fake.moves()


def test_the_controller_force_limit_is_a_protective_stop():
    fake, a = arm(envelope=SafetyEnvelope(max_tcp_force_n=400.0).around(DOWN))
    fake.force_fn = lambda f: [0.0, 0.0, 200.0 if f.pose[0] > 0.31 else 0.0, 0, 0, 0]
    with pytest.raises(MotionFault):
        a.move_to((0.33, 0.0, 0.3) + DOWN, 0.5)
    assert fake.protective_stop


def test_speed_outside_ur_rtde_range_raises_value_error():
    fake, _ = arm()
    with pytest.raises(ValueError, match='within'):
        fake.control().moveL([0.3, 0.0, 0.3, *DOWN], 4.0, 1.0)


def test_stop_runs_stop_script_even_if_stop_l_fails():
    fake, a = arm()
    fake.lose_link()
    a.stop()                                              # no exception escapes
    fake.restore_link()
    fake.control().reconnect()
    a.stop()
    assert [c[0] for c in fake.commands][-2:] == ['stopL', 'stopScript']
    assert not fake.program_running


def test_envelope_files_are_validated(tmp_path):
    good = tmp_path / 'ok.yaml'
    good.write_text('max_tcp_speed_m_s: 0.1\nworkspace_low_m: [0.2, -0.2, 0.05]\n'
                    'max_yaw_rad: 0.5\n')
    env = SafetyEnvelope.from_yaml(good)
    assert env.max_tcp_speed_m_s == 0.1 and env.workspace_low_m == (0.2, -0.2, 0.05)
    assert env.max_yaw_rad == 0.5
    for text, match in (('max_tcp_speed_m_s: 3.0\n', 'not a safety envelope'),
                        ('speed: 0.1\n', 'unknown'),
                        ('workspace_low_m: [1, 1, 1]\n', 'low < high'),
                        ('max_tcp_force_n: .nan\n', 'finite'),
                        ('max_tilt_rad: 2.0\n', 'not a safety envelope'),
                        ('- 1\n', 'mapping')):
        bad = tmp_path / 'bad.yaml'
        bad.write_text(text)
        with pytest.raises(ValueError, match=match):
            SafetyEnvelope.from_yaml(bad)


def test_rotation_angle_against_rotation_matrices():
    rng = np.random.default_rng(1)
    for _ in range(200):
        a, b = rng.normal(0, 1.5, 3), rng.normal(0, 1.5, 3)
        ref = (Rotation.from_rotvec(a).inv() * Rotation.from_rotvec(b)).magnitude()
        assert rotation_angle(a, b) == pytest.approx(ref, abs=1e-9)


def test_the_shipped_envelope_file_is_the_default():
    import pathlib
    path = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'safety_envelope.yaml'
    assert SafetyEnvelope.from_yaml(path) == SafetyEnvelope()


def test_travel_turns_back_in_legs_within_the_rotation_per_command():
    """A reset from a tool turned 0.9 rad about its axis: two legs of 0.45 rad, not one."""
    start = np.concatenate([[0.3, 0.0, 0.3], turned(DOWN, [0, 0, 1.0], 0.9)])
    fake = FakeUr(pose=tuple(start), real_time_factor=0.0)
    env = SafetyEnvelope().around(DOWN)
    a = UrArm(fake.control(), fake.receive(), env, clock=fake.clock)
    target = np.array((0.35, 0.05, 0.3) + DOWN)
    with pytest.raises(EnvelopeError, match='max_rotation_rad'):
        a.move_to(target, 2.0)                           # one command: refused
    assert not fake.moves()
    a.travel(target)
    moves = fake.moves()
    assert len(moves) == 2
    poses = [start] + moves
    for before, after in zip(poses, poses[1:]):
        assert rotation_angle(before[3:], after[3:]) <= env.max_rotation_rad
    assert moves[-1] == pytest.approx(target)
    assert rotation_angle(moves[0][3:], turned(DOWN, [0, 0, 1.0], 0.45)) < 1e-6
    assert moves[0][:3] == pytest.approx([0.325, 0.025, 0.3])
