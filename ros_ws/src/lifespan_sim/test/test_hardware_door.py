"""
Door-Opening on the hardware path: marker calibration, angles, and the reset/step core.

Against the synthetic door (ArUco markers rendered at known poses through a pinhole
camera, moved kinematically by the ur_rtde fake's TCP): the recovered handle and door
angles are within 1.5 deg over the task's range, a press-and-pull opens the door with the
sim's reward, and every fault ends the step with the arm stopped.
"""

import math

from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.hardware.arm import RobotFault, UrArm
from lifespan_sim.hardware.door import DoorCalibration, dry_run_door, HardwareDoorConfig, \
    HardwareDoorService, sim_ready_yz
from lifespan_sim.hardware.envelope import SafetyEnvelope
import numpy as np
import pytest


@pytest.fixture
def rig():
    fake, door, calibration = dry_run_door('tool1')
    door.attach(fake)
    arm = UrArm(fake.control(), fake.receive(), clock=fake.clock, keepalive=False)
    service = HardwareDoorService(arm, door.source(), calibration,
                                  HardwareDoorConfig(task=DoorOpeningConfig(tool='tool1')))
    return fake, door, calibration, service


@pytest.mark.parametrize('handle_deg, door_deg', [(0, 0), (10, 0), (20, 5), (30, 15),
                                                  (40, 30), (45, 35), (0, 25)])
def test_the_markers_give_handle_and_door_within_1_5_degrees(rig, handle_deg, door_deg):
    _, door, calibration, _ = rig
    door.handle, door.door = math.radians(handle_deg), math.radians(door_deg)
    handle, opening = calibration.angles(door.render())
    assert abs(math.degrees(handle) - handle_deg) < 1.5
    assert abs(math.degrees(opening) - door_deg) < 1.5


def test_calibration_refuses_a_hidden_marker_and_a_too_small_motion(rig):
    _, door, calibration, _ = rig
    shut = door.render()
    door.door = math.radians(2.0)
    small = door.render()
    door.door, door.handle = 0.0, math.radians(20.0)
    pressed = door.render()
    with pytest.raises(ValueError, match=r'opened image moved its marker by 2\.\d deg'):
        DoorCalibration.calibrate(shut, small, pressed, calibration.ready_pose,
                                  calibration.intrinsics)
    door.hide_door = True
    with pytest.raises(ValueError, match='marker 10 not seen in the shut image'):
        DoorCalibration.calibrate(door.render(), small, pressed, calibration.ready_pose,
                                  calibration.intrinsics)


def test_calibration_file_round_trip_and_a_malformed_one(rig, tmp_path):
    _, _, calibration, _ = rig
    calibration.save(tmp_path / 'door.json')
    loaded = DoorCalibration.load(tmp_path / 'door.json')
    for key in ('door_shut', 'hinge_axis', 'handle_rest', 'handle_axis', 'ready_pose'):
        assert np.array_equal(getattr(loaded, key), getattr(calibration, key))
    (tmp_path / 'bad.json').write_text('{"intrinsics": [1, 2]}')
    with pytest.raises(ValueError, match='not a door calibration'):
        DoorCalibration.load(tmp_path / 'bad.json')


def test_the_observation_is_in_the_sims_coordinates():
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'))
    try:
        obs, _ = env.reset(seed=0)
    finally:
        env.close()
    assert np.allclose(obs[1:3], sim_ready_yz('tool1'), atol=2e-3)


def test_press_then_pull_opens_the_door_with_the_sims_reward(rig):
    fake, door, _, service = rig
    ok, message, obs = service.reset()
    assert ok, message
    assert np.allclose(obs, [0.0, *sim_ready_yz('tool1'), 0.0, 0.0], atol=5e-3)
    replies = [service.step(a) for a in ([0, 0, -0.5], [0, -1, 0], [0, -1, 0], [0, -1, 0])]
    assert all(r.success for r in replies), [r.message for r in replies]
    last = replies[-1]
    assert last.terminated and last.task_success
    door_angle = last.observation[4]
    assert door_angle >= math.radians(30.0)
    # the sim's rule: the bonus of the steps left, plus success_extra (2 by default)
    assert last.task_reward == pytest.approx(door_angle / math.radians(30.0) * (1 + 6 - 4) + 2.0)
    assert replies[0].observation[3] > 0.25 and replies[0].observation[4] == 0.0  # pressed
    assert not service.step([0, 0, 0]).success          # the episode is over
    env = SafetyEnvelope()
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    assert all(np.all(m[:3] >= lo) and np.all(m[:3] <= hi) for m in fake.moves())


def test_a_rotation_action_turns_the_tool_about_base_x(rig):
    fake, _, _, service = rig
    assert service.reset()[0]
    reply = service.step([0.5, 0.0, 0.0])
    assert reply.success, reply.message
    assert reply.observation[0] == pytest.approx(0.15, abs=1e-6)


def test_reset_refuses_a_door_that_did_not_shut(rig):
    _, door, _, service = rig
    door.jammed_open = math.radians(10.0)
    reply = service.reset()
    assert not reply.success and 'not back within 2.0 deg' in reply.message
    assert reply.start_refused and not reply.robot_fault
    assert not service.step([0, 0, 0]).success


def test_lost_markers_stop_the_arm_and_fail_the_step(rig):
    fake, door, _, service = rig
    assert service.reset()[0]
    door.hide_door = True
    reply = service.step([0, 0, -0.2])
    assert not reply.success and 'lost for more than 3 frames' in reply.message
    assert reply.robot_fault and [c[0] for c in fake.commands][-1] == 'stopL'
    assert not service.step([0, 0, 0]).success          # not counted: reset first


def test_a_protective_stop_fails_the_step_and_nothing_is_unlocked(rig):
    fake, _, _, service = rig
    assert service.reset()[0]
    fake.trigger_protective_stop()
    reply = service.step([0, 0, -0.2])
    assert not reply.success and 'protective stop' in reply.message and reply.robot_fault
    assert not fake.commands or 'unlock' not in str(fake.commands)
    ok, message, _ = service.reset()
    assert not ok and 'protective stop' in message
    fake.clock.sleep(5.0)
    fake.operator_clear()
    assert service.clear_fault()[0]
    assert service.reset()[0]


def test_a_rotation_only_turn_takes_about_the_control_period(rig):
    fake, _, _, service = rig
    assert service.reset()[0]
    t0 = fake.t
    assert service.step([1.0, 0.0, 0.0]).success               # 0.3 rad, no translation
    assert fake.t - t0 < 1.0


def test_joint_angles_are_read_and_a_nan_reading_is_a_fault(rig):
    fake, _, _, service = rig
    assert np.allclose(service.joint_positions(), fake.q)
    fake.nan_reading = True
    with pytest.raises(RobotFault, match='joint angles'):
        service.joint_positions()


def test_the_calibrate_command_writes_a_door_calibration(rig, tmp_path):
    import cv2
    from lifespan_sim.hardware.calibrate import main
    _, door, calibration, _ = rig
    paths = []
    for name, handle, opening in (('shut', 0, 0), ('opened', 0, 20), ('pressed', 30, 0)):
        door.handle, door.door = math.radians(handle), math.radians(opening)
        paths.append(str(tmp_path / ('%s.png' % name)))
        cv2.imwrite(paths[-1], door.render())
    k = door.K
    args = ['--door', '--shut', paths[0], '--opened', paths[1], '--pressed', paths[2],
            '--intrinsics', '%g,%g,%g,%g' % (k[0, 0], k[1, 1], k[0, 2], k[1, 2]),
            '--door-marker', '10', '--handle-marker', '11', '--out', str(tmp_path / 'd.json')]
    assert main(args + ['--ready-pose', ','.join(str(v) for v in calibration.ready_pose)]) == 0
    loaded = DoorCalibration.load(tmp_path / 'd.json')
    door.handle, door.door = math.radians(35), math.radians(25)
    handle, opening = loaded.angles(door.render())
    assert abs(math.degrees(handle) - 35) < 1.5 and abs(math.degrees(opening) - 25) < 1.5
    assert main(args + ['--ready-pose', '1,2,3']) == 2            # refused with the reason
