"""
hardware_node (dry run: the model of ur_rtde, synthetic camera) serves policy_node like sim_node.

The whole graph without hardware: a checkpoint trained in the sim runs its executions
through hardware_node's reset/step; every command the fake received is inside the safety
envelope; bad parameters are refused with the reason.
"""

from graph_harness import Spinning
from lifespan_policy.policy_node import PolicyNode
from lifespan_policy.runner import run
from lifespan_policy.train import TrainConfig
from lifespan_sim.hardware.envelope import SafetyEnvelope
from lifespan_sim.hardware_node import HardwareNode, shipped_envelope
import numpy as np
import pytest
from rclpy.parameter import Parameter


def test_policy_node_runs_a_sim_policy_on_the_fake_robot(ros_context, tmp_path):
    config = TrainConfig(method='baseline', tool='tool1', seed=2, learning_starts=40)
    run(config, 80, tmp_path / 'run', checkpoint_every=5)
    hw = HardwareNode(context=ros_context, parameter_overrides=[
        Parameter('fake_robot', value=True)])
    policy = PolicyNode(context=ros_context, parameter_overrides=[
        Parameter('checkpoint', value=str(tmp_path / 'run' / 'checkpoint.zip')),
        Parameter('executions', value=1), Parameter('estimate_rul', value=False)])
    g = Spinning(ros_context, hw, policy)
    start, rows = hw.scene.object_xy.copy(), []
    try:
        for _ in range(2):
            # Between executions the operator puts the object back, as in a trial: a push
            # may leave it outside the start region, and the reset then refuses to start.
            hw.scene.object_xy = start.copy()
            rows += policy.execute()[0]
    finally:
        g.close()
    assert len(rows) == 2 and all(1 <= r['steps'] <= 20 for r in rows)
    env = SafetyEnvelope.from_yaml(shipped_envelope())
    moves = hw.fake.moves()
    assert len(moves) >= 2 * 3 + rows[0]['steps'] + rows[1]['steps']
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    assert all(np.all(m[:3] >= lo) and np.all(m[:3] <= hi) for m in moves)
    assert [c[0] for c in hw.fake.commands][-2:] == ['stopL', 'stopScript']      # closed


def test_with_no_robot_configured_it_serves_and_says_why(ros_context):
    from lifespan_interfaces.srv import ResetEpisode, StepEpisode
    g = Spinning(ros_context, HardwareNode(context=ros_context))
    try:
        reply = g.call(g.client(ResetEpisode, 'reset'), ResetEpisode.Request(seed=0))
        assert not reply.success and 'robot_ip' in reply.message
        reply = g.call(g.client(StepEpisode, 'step'), StepEpisode.Request(action=[0.0, 0.0]))
        assert not reply.success and 'robot_ip' in reply.message
    finally:
        g.close()


def test_door_opening_dry_run_through_the_services_and_topics(ros_context, tmp_path):
    from lifespan_interfaces.srv import ResetEpisode, StepEpisode
    from sensor_msgs.msg import JointState
    config = TrainConfig(method='baseline', task='door_opening', tool='tool1', seed=1,
                         learning_starts=20)
    run(config, 30, tmp_path / 'run', checkpoint_every=2)
    hw = HardwareNode(context=ros_context, parameter_overrides=[
        Parameter('task', value='door_opening'), Parameter('fake_robot', value=True)])
    policy = PolicyNode(context=ros_context, parameter_overrides=[
        Parameter('checkpoint', value=str(tmp_path / 'run' / 'checkpoint.zip')),
        Parameter('executions', value=2), Parameter('estimate_rul', value=False)])
    g = Spinning(ros_context, hw, policy)
    joints = g.subscribe(JointState, '/hardware_node/joint_states')
    door = g.subscribe(JointState, '/hardware_node/door_state')
    try:
        rows, _ = policy.execute()                      # a sim policy on the fake door
        reset, step = g.client(ResetEpisode, 'reset'), g.client(StepEpisode, 'step')
        assert g.call(reset, ResetEpisode.Request(seed=0)).success
        replies = [g.call(step, StepEpisode.Request(action=a)) for a in (
            [0.0, 0.0, -0.5], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0])]
    finally:
        g.close()
    assert len(rows) == 2 and all(1 <= r['steps'] <= 6 for r in rows)
    assert all(r.success for r in replies) and replies[-1].task_success   # pressed, pulled
    assert len(joints) >= 4 and len(joints[-1].position) == 6
    assert door and door[-1].name == ['door_hinge', 'door_handle']
    assert door[-1].position[0] == pytest.approx(replies[-1].observation[4], abs=1e-6)


@pytest.mark.parametrize('params, match', [
    ({'robot_ip': '10.0.0.2'}, 'calibration_file'),
    ({'task': 'door_opening', 'robot_ip': '10.0.0.2'}, 'door calibration'),
    ({'task': 'pushing', 'fake_robot': True}, 'task must be one of')])
def test_bad_hardware_parameters_are_refused(ros_context, params, match):
    with pytest.raises(ValueError, match=match):
        HardwareNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
