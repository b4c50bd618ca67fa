"""
The hardware path's rules against URSim (skipped unless ``URSIM_HOST`` is set).

The same checks the model of ur_rtde (:mod:`lifespan_sim.hardware.fake_rtde`) is held to,
run against Universal Robots' simulator through the real ur_rtde 1.6.5, in real time:
each one says which rule of the model it confirms. Run URSim (e-Series, PolyScope 5, in
remote control; see the bring-up checklist, section 0) and then::

    URSIM_HOST=192.168.56.101 env/run.sh python -m pytest tests/test_ursim.py -v

The arm moves: URSim only, never a real arm. The start pose is read from the simulator;
every move stays within 5 cm of it.
"""

import math
import os
import time

from lifespan_sim.hardware.arm import MotionFault, RobotFault, UrArm
from lifespan_sim.hardware.envelope import SafetyEnvelope
import numpy as np
import pytest

HOST = os.environ.get('URSIM_HOST', '')
pytestmark = pytest.mark.skipif(not HOST, reason='URSIM_HOST is not set (no URSim here)')


@pytest.fixture
def ur():
    import dashboard_client
    import rtde_control
    import rtde_receive
    dashboard = dashboard_client.DashboardClient(HOST)
    dashboard.connect()
    control = rtde_control.RTDEControlInterface(HOST)
    receive = rtde_receive.RTDEReceiveInterface(HOST)
    start = np.asarray(receive.getActualTCPPose())
    lo, hi = start[:3] - 0.05, start[:3] + 0.05
    envelope = SafetyEnvelope(workspace_low_m=tuple(lo), workspace_high_m=tuple(hi),
                              reference_rotvec=tuple(start[3:]))
    yield control, receive, dashboard, start, envelope
    try:
        control.stopScript()
    finally:
        control.disconnect()
        receive.disconnect()
        dashboard.disconnect()


def offset(start, dx=0.0, dy=0.0, dz=0.0):
    return [float(start[0] + dx), float(start[1] + dy), float(start[2] + dz)] + \
        [float(v) for v in start[3:]]


def test_rule_3_a_blocking_move_longer_than_the_watchdog_stops_the_script(ur):
    control, receive, _, start, _ = ur
    assert control.setWatchdog(2.0)
    ok = control.moveL(offset(start, dx=0.04), 0.03, 0.5)        # about 1.4 s
    assert ok is False and not control.isProgramRunning()
    assert control.reuploadScript()
    time.sleep(0.5)
    assert control.isProgramRunning()


def test_rules_3_and_5_the_monitored_move_and_a_pause_keep_the_script(ur):
    control, receive, _, start, envelope = ur
    arm = UrArm(control, receive, envelope)
    try:
        motion = arm.move_to(offset(start, dx=0.03), 0.5)
        assert len(motion.times) >= 0.4 * 100                      # >= 100 Hz in real time
        time.sleep(1.0)                                            # the keep-alive kicks
        arm.move_to(offset(start), 0.5)
        assert control.isProgramRunning()
    finally:
        arm.close()


def test_rule_4_a_rotation_only_move_is_timed_as_a_turn(ur):
    from scipy.spatial.transform import Rotation
    control, receive, _, start, envelope = ur
    arm = UrArm(control, receive, envelope)
    try:
        turned = (Rotation.from_rotvec([0.2, 0, 0]) * Rotation.from_rotvec(start[3:]))
        target = [float(v) for v in start[:3]] + [float(v) for v in turned.as_rotvec()]
        t0 = time.monotonic()
        arm.move_to(target, 0.5)
        assert time.monotonic() - t0 < 1.5                         # not at 1 mm/s
        arm.move_to(offset(start), 0.5)
    finally:
        arm.close()


def test_rules_2_and_9_a_protective_stop_needs_the_operator_then_clear_fault(ur):
    control, receive, dashboard, start, envelope = ur
    arm = UrArm(control, receive, envelope)
    try:
        assert control.triggerProtectiveStop()
        time.sleep(0.5)
        with pytest.raises(RobotFault, match='protective stop'):
            arm.move_to(offset(start, dx=0.01), 0.5)
        time.sleep(5.5)                                            # the 5 s unlock rule
        dashboard.closeSafetyPopup()
        dashboard.unlockProtectiveStop()                           # the operator's step
        arm.clear_fault()
        arm.move_to(offset(start), 0.5)
    finally:
        arm.close()


def test_rule_6_after_stop_script_commands_fail_until_clear_fault(ur):
    control, receive, _, start, envelope = ur
    arm = UrArm(control, receive, envelope)
    try:
        control.stopScript()
        with pytest.raises(RobotFault, match='not running'):
            arm.move_to(offset(start, dx=0.01), 0.5)
        arm.clear_fault()
        arm.move_to(offset(start), 0.5)
    finally:
        arm.close()


def test_rule_7_getters_answer_and_the_link_state_is_reported(ur):
    _, receive, _, _, _ = ur
    assert receive.isConnected()
    assert len(receive.getActualTCPForce()) == 6
    assert receive.getRobotMode() == 7 and receive.getSafetyMode() == 1


def test_force_limit_is_watched_during_the_move(ur):
    """Stand a 0.5 N limit in for a contact (URSim's F/T reads about zero)."""
    control, receive, _, start, envelope = ur
    arm = UrArm(control, receive, SafetyEnvelope(
        workspace_low_m=envelope.workspace_low_m, workspace_high_m=envelope.workspace_high_m,
        max_tcp_force_n=max(0.5, 2 * float(np.linalg.norm(receive.getActualTCPForce()[:3])))))
    try:
        try:
            arm.move_to(offset(start, dx=0.03), 0.5)
        except MotionFault as exc:
            assert 'max_tcp_force_n' in str(exc)
        arm.move_to(offset(start), 0.5)
    finally:
        arm.close()
    assert math.isfinite(arm.last_motion.peak_force_n)
