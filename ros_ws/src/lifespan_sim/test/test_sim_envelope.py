"""
The robot's safety envelope in the simulator, and a door that holds like a door.

The envelope is read from the same file by the same reader as hardware_node's; a yank is
stopped in the simulator as the model of ur_rtde stops it on the arm (``robot_fault``,
the episode ends); a stopped execution returns less than any completed one; a latched
door does not open under a pull up to the arm's limit, and a pull does not drag the
handle down; pressing the handle open takes about its spring's torque.
"""

import math

from lifespan_sim.door_opening import DoorOpeningConfig, DoorOpeningEnv
from lifespan_sim.hardware.arm import MotionFault, UrArm
from lifespan_sim.hardware.envelope import SafetyEnvelope, shipped_envelope
from lifespan_sim.hardware.fake_rtde import FakeUr
from lifespan_sim.object_moving import ObjectMovingConfig, ObjectMovingEnv
from lifespan_sim.sim_envelope import ForceMonitor
from lifespan_sim.sim_service import SimService
from lifespan_sim.tasks import DoorOpeningTask, ObjectMovingTask
import numpy as np
import pytest

HOOK_PULL = [0.0, -1.0, 0.0]     # a full-speed pull on the latched handle, nothing pressed


@pytest.fixture(scope='module')
def door():
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1'))
    yield env
    env.close()


def test_one_file_one_reader():
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
    try:
        env.reset(seed=0)
        sim = env._sim_envelope.envelope
    finally:
        env.close()
    shipped = SafetyEnvelope.from_yaml(shipped_envelope())
    import lifespan_sim.hardware_node as hardware_node
    assert hardware_node.shipped_envelope is shipped_envelope     # the same function
    for name in ('workspace_low_m', 'workspace_high_m', 'max_tcp_speed_m_s',
                 'max_tcp_force_n', 'max_tilt_rad', 'max_yaw_rad', 'max_rotation_rad'):
        assert getattr(sim, name) == getattr(shipped, name)
    assert sim.max_tcp_force_n == 80.0
    assert sim.reference_rotvec is not None         # centred on the ready orientation


def test_the_monitor_reads_at_the_loop_rate_from_held_substeps():
    env = SafetyEnvelope()
    monitor = ForceMonitor(env, loop_hz=125.0)
    monitor.begin(0.0)
    dt = 1.0 / 240.0
    read = [monitor.reads((k + 1) * dt, (k + 2) * dt) for k in range(240)]
    # 125 instants a second, each in exactly one substep's hold: about half of them read
    assert sum(read) in (124, 125)
    spike = [0.0, 0.0, 200.0, 0.0, 0.0, 0.0]
    stops = sum(monitor.read((k + 1) * dt, (k + 2) * dt, spike) is not None
                for k in range(240))
    assert stops == sum(read)         # a one-substep spike stops the arm if it is read
    assert monitor.read(dt, 2 * dt, [79.0, 0, 0, 0, 0, 0]) is None


def test_a_yank_is_stopped_as_the_arm_stops_it(door):
    obs, _ = door.reset(seed=1)
    obs, reward, terminated, truncated, info = door.step(HOOK_PULL)
    assert terminated and not truncated and not info['task_success']
    assert info['robot_fault'] and info['envelope_stop'].startswith('protective stop')
    assert 'max_tcp_force_n 80.0' in info['envelope_stop']
    assert reward == DoorOpeningTask(door.config).stop_outcome(obs, 1).reward
    lo = -0.02 / math.radians(30)           # the door twice its end stop beyond shut
    assert reward == pytest.approx(6 * lo - (1.0 - lo))      # hi: 1 (no handle_reward)
    with pytest.raises(RuntimeError, match='after the episode ended'):
        door.step(HOOK_PULL)
    # the arm held where it stopped: the rest of the period moved it by little
    assert abs(float(obs[1]) - door.robot.tool_pose()[0][1]) < 0.02

    # The same pull on the model of ur_rtde against the same file: a latch's stiffness
    # (the sim's latched pull: about 120 N after 6 cm) stops the arm at the limit.
    down = (math.pi, 0.0, 0.0)
    fake = FakeUr(pose=(0.4, 0.3, 0.5) + down, real_time_factor=0.0)
    fake.force_fn = lambda f: [0.0, min(2000.0 * max(0.0, 0.3 - f.pose[1]), 150.0),
                               0.0, 0.0, 0.0, 0.0]
    arm = UrArm(fake.control(), fake.receive(),
                SafetyEnvelope.from_yaml(shipped_envelope()).around(down), clock=fake.clock)
    with pytest.raises(MotionFault, match='max_tcp_force_n 80.0'):
        arm.move_to((0.4, 0.24, 0.5) + down, 0.5)
    assert fake.pose[1] > 0.24 + 1e-3                    # stopped short, as the sim's arm


def test_sim_node_says_robot_fault_and_still_gives_the_step(door):
    service = SimService(door)
    assert service.reset(1)[0]
    reply = service.step(HOOK_PULL)
    assert not reply.success and reply.robot_fault and reply.terminated
    assert reply.envelope_stop.startswith('protective stop') and 'envelope' in reply.message
    assert len(reply.observation) == 5 and reply.loads.n_samples > 0
    assert reply.peak_force_n > 80.0
    assert 'no episode in progress' in service.step(HOOK_PULL).message


def test_a_refused_command_moves_nothing(tmp_path):
    """A box that ends 1 cm ahead of the start (envelope_file): the first push is refused."""
    text = shipped_envelope().read_text().replace('workspace_high_m: [0.80,',
                                                  'workspace_high_m: [0.17,')
    assert 'workspace_high_m: [0.17,' in text
    (tmp_path / 'box.yaml').write_text(text)
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1',
                                             envelope_file=str(tmp_path / 'box.yaml')))
    try:
        env.reset(seed=2)
        before = env.robot.tool_pose()[0].copy()
        assert before[0] < 0.17
        obs, reward, terminated, truncated, info = env.step([1.0, 0.0])
        assert terminated and not info['robot_fault'] and not info['task_success']
        assert info['envelope_stop'].startswith('command refused')
        assert 'outside the workspace box' in info['envelope_stop']
        assert np.allclose(env.robot.tool_pose()[0], before, atol=1e-6)    # nothing moved
        assert reward == ObjectMovingTask(env.config).stop_outcome(obs, 1).reward
        # holding still from there: 20 steps of this state's reward, less one step's range
        d_goal, d_ee = np.abs(obs[2:]), np.linalg.norm(obs[:2])
        held = -(d_goal[0] + d_goal[1] + 0.5 * d_ee)
        assert reward == pytest.approx(20 * held - 2.0 * (1.5 * (0.65 + 0.70)), rel=1e-6)
        assert env.load_history().n_samples == 0
    finally:
        env.close()


def test_a_stopped_door_returns_less_than_any_completed_one():
    config = DoorOpeningConfig()
    rules, T = DoorOpeningTask(config), config.max_episode_steps
    lowest = -0.01 / config.target_angle_rad        # the door at its end stop
    highest = 1.0 + config.handle_reward            # short of the target, handle pressed
    worst_completed = T * lowest
    for t in range(1, T + 1):
        obs = np.zeros(5, dtype=np.float32)
        best_before = (t - 1) * highest
        assert best_before + rules.stop_outcome(obs, t).reward < worst_completed
        assert not rules.stop_outcome(obs, t).success
    # the least penalty of that kind: no more than one step's range below it
    lo, hi = rules.step_reward_range()
    assert rules.stop_outcome(obs, 1).reward == pytest.approx(T * lo - (hi - lo))


def test_a_stopped_push_returns_less_than_holding_still_from_there():
    config = ObjectMovingConfig()
    rules, T = ObjectMovingTask(config), config.max_episode_steps
    lo, hi = rules.step_reward_range()
    assert (lo, hi) == pytest.approx((-1.5 * (0.65 + 0.70), 1.5 * (0.65 + 0.70)))
    rng = np.random.default_rng(0)
    for _ in range(200):
        obs = rng.uniform(-0.4, 0.4, 4).astype(np.float32)
        t = int(rng.integers(1, T + 1))
        r = rules.outcome(obs, t).reward
        stop = rules.stop_outcome(obs, t)
        held = (T - t + 1) * r              # steps t..T at this state's reward
        assert stop.reward == pytest.approx(held - (hi - lo))
        assert stop.reward < held and not stop.success and not stop.truncated
    # a hand-worked stop: object 0.1 m short in x, 0.02 in y, tool 0.3 m off; step 15 of 20
    obs = np.array([0.3, 0.0, -0.1, 0.02], dtype=np.float32)
    step = -(0.1 + 0.02 + 0.5 * 0.3)
    assert rules.stop_outcome(obs, 15).reward == pytest.approx(6 * step - 4.05, rel=1e-6)
    # the bound holds over the whole workspace
    low, high = np.array(config.workspace_low_m), np.array(config.workspace_high_m)
    corner = np.concatenate([high - low, high - np.array(config.goal_xy_m)])
    assert rules.outcome(corner.astype(np.float32), 1).reward >= lo


def test_holding_still_keeps_the_reward_of_the_state():
    """The rule's premise: action 0 leaves the tool and the object, so each step pays the same."""
    env = ObjectMovingEnv(ObjectMovingConfig(tool='tool1'))
    try:
        env.reset(seed=4)
        for _ in range(3):
            env.step([1.0, 0.0])
        rewards = [env.step([0.0, 0.0])[1] for _ in range(4)]
        assert max(rewards) - min(rewards) < 1e-3 * abs(rewards[0])
    finally:
        env.close()


def test_the_envelope_can_be_turned_off_and_then_nothing_stops():
    env = DoorOpeningEnv(DoorOpeningConfig(tool='tool1', envelope=False))
    try:
        env.reset(seed=1)
        _, _, terminated, _, info = env.step(HOOK_PULL)
        assert 'envelope_stop' not in info and not terminated
        assert env.last_peak_force_n > 80.0
    finally:
        env.close()
    with pytest.raises(ValueError, match='envelope_file'):
        DoorOpeningConfig(envelope_file='/no/such/envelope.yaml')


# -- the door as a door -----------------------------------------------------------------


def _push_handle(env, force_n, direction, steps=240):
    """Apply ``force_n`` along ``direction`` at the lever's middle; return (handle, door)."""
    c, cfg = env.client, env.config
    lever = np.array([cfg.pivot_xz_m[0] + cfg.lever_length_m / 2,
                      cfg.door_y_m - 0.01 - cfg.lever_standoff_m, cfg.pivot_xz_m[1]])
    far = env.robot.ik([0.15, -0.35, 0.3], rest=list(env._q0))
    env.robot.reset_joints(far)             # the arm out of the way
    env.robot.hold(far)
    for _ in range(steps):
        env._springs()
        c.applyExternalForce(env.door, 1, list(force_n * np.asarray(direction, float)),
                             list(lever), c.WORLD_FRAME)
        c.stepSimulation()
    return env.angles()


def test_a_latched_door_does_not_open_under_a_pull_up_to_the_arm_limit(door):
    for pull in (20.0, 70.0, 80.0):
        door.reset(seed=0)
        handle, angle = _push_handle(door, pull, [0.0, -1.0, 0.0])
        assert math.degrees(angle) < 1.0, pull            # the bolt holds
        assert handle < door.config.unlatch_rad, pull     # and the pull turns no handle


def test_pressing_the_handle_open_takes_about_its_spring_torque(door):
    cfg = door.config
    arm = cfg.lever_length_m / 2
    door.reset(seed=0)
    k = door._springs_scale
    # The spring's torque at the unlatch angle, less what the handle's own weight gives
    # (0.2 kg at 10 cm, 0.2 N m: the sim's handle is not balanced), over the lever arm.
    weight = door.client.getDynamicsInfo(door.door, 1)[0] * 9.81 * arm
    needed = (k * cfg.handle_stiffness_nm_rad * cfg.unlatch_rad - weight) / arm
    handle, _ = _push_handle(door, 0.8 * needed, [0.0, 0.0, -1.0], steps=480)
    assert handle < cfg.unlatch_rad                    # 80% of it: still latched
    door.reset(seed=0)
    handle, _ = _push_handle(door, 1.25 * needed, [0.0, 0.0, -1.0], steps=480)
    assert handle >= cfg.unlatch_rad                   # 125% of it: unlatched
    assert not door._latched


def test_opening_to_30_deg_takes_about_the_door_spring_torque(door):
    cfg = door.config
    door.reset(seed=0)
    k = door._springs_scale
    c = door.client
    door._set_latch(False)
    radius = cfg.hinge_x_m - cfg.pivot_xz_m[0]          # the handle's pivot from the hinge
    torque_30 = k * cfg.door_stiffness_nm_rad * cfg.target_angle_rad
    far = door.robot.ik([0.15, -0.35, 0.3], rest=list(door._q0))
    door.robot.reset_joints(far)
    door.robot.hold(far)
    angles = {}
    for share in (0.8, 1.25):
        c.resetJointState(door.door, 0, 0.0, 0.0)
        door._set_latch(False)
        for _ in range(1200):
            door._springs()
            door._set_latch(False)
            a = c.getJointState(door.door, 0)[0]
            # a pull normal to the panel at the handle's place, of the torque asked for
            force = share * torque_30 / radius
            normal = np.array([math.sin(a), -math.cos(a), 0.0])
            pos = np.array([cfg.hinge_x_m - radius * math.cos(a),
                            cfg.door_y_m - radius * math.sin(a), cfg.pivot_xz_m[1]])
            c.applyExternalForce(door.door, 0, list(force * normal), list(pos), c.WORLD_FRAME)
            c.stepSimulation()
        angles[share] = c.getJointState(door.door, 0)[0]
    assert angles[0.8] < cfg.target_angle_rad < angles[1.25]
