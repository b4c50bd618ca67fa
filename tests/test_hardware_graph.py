"""
hardware_node (dry run: ur_rtde fake, synthetic camera) serves policy_node like sim_node.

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
        Parameter('executions', value=2), Parameter('estimate_rul', value=False)])
    g = Spinning(ros_context, hw, policy)
    try:
        rows, summary = policy.execute()
    finally:
        g.close()
    assert len(rows) == 2 and all(1 <= r['steps'] <= 20 for r in rows)
    env = SafetyEnvelope.from_yaml(shipped_envelope())
    moves = hw.fake.moves()
    assert len(moves) >= 2 * 3 + rows[0]['steps'] + rows[1]['steps']
    lo, hi = np.array(env.workspace_low_m), np.array(env.workspace_high_m)
    assert all(np.all(m[:3] >= lo) and np.all(m[:3] <= hi) for m in moves)
    assert [c[0] for c in hw.fake.commands][-2:] == ['servoStop', 'stopScript']  # closed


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


@pytest.mark.parametrize('params, match', [
    ({'robot_ip': '10.0.0.2'}, 'calibration_file'),
    ({'task': 'door_opening', 'fake_robot': True}, 'object_moving only')])
def test_bad_hardware_parameters_are_refused(ros_context, params, match):
    with pytest.raises(ValueError, match=match):
        HardwareNode(context=ros_context, parameter_overrides=[
            Parameter(k, value=v) for k, v in params.items()])
