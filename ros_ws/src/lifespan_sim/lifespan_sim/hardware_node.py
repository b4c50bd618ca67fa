"""
hardware_node: the real UR5e behind the same ``reset`` / ``step`` services as sim_node.

A thin adapter over :class:`~lifespan_sim.hardware.service.HardwareService` (Object-Moving)
or :class:`~lifespan_sim.hardware.door.HardwareDoorService` (Door-Opening). The arm is
driven through ur_rtde at ``robot_ip`` behind the safety envelope of ``envelope_file``; the
camera is a RealSense colour stream, and ``calibration_file`` holds the table homography
(Object-Moving, ``lifespan-calibrate``) or the door's marker calibration (Door-Opening,
``lifespan-calibrate door``). Each step publishes, as sim_node does, the TCP wrench
(``~/wrench``, frame ``tcp``), the joint angles (``~/joint_states``, ``getActualQ``), and
the object's pose (``~/object_pose``, frame ``base``) or the door's state (``~/door_state``,
``door_hinge`` and ``door_handle``); ``~/tool_loads`` stays silent. The step reply's
``loads`` are rebuilt from the monitoring loop's TCP wrench samples, one contact per
sample on the tool's outline (:class:`~lifespan_sim.wrist_sensor.TcpWrist`; the sensor is
zeroed at each episode's start pose), so fea_node can estimate a real execution's RUL and
``lifespan-trial`` records it in the ledger of that physical tool.

``fake_robot:=true`` runs a dry run without hardware: the model of ur_rtde
(:mod:`~lifespan_sim.hardware.fake_rtde`, on its virtual clock) and a synthetic camera of
the table or the door (:mod:`~lifespan_sim.hardware.synthetic`), calibrated at start.

After a protective or emergency stop (or a lost link, or lost tracking) the step or reset
answers ``success=false`` with ``robot_fault=true``. The operator clears the cause on the
pendant and calls ``~/clear_fault`` (std_srvs/Trigger): the node re-uploads the control
script, re-arms the watchdog and checks the arm, and the next reset works; no restart.

The node refuses to start when DDS discovery reaches beyond the host
(``ROS_AUTOMATIC_DISCOVERY_RANGE`` unset or ``SUBNET``, or a static peer off the host)
unless DDS security is enforced (``ROS_SECURITY_ENABLE=true``,
``ROS_SECURITY_STRATEGY=Enforce``, ``ROS_SECURITY_KEYSTORE``) or ``network_waiver`` gives
the operator's reason, which is logged: its ``step`` moves the arm
(:func:`lifespan_tools.discovery.network_exposure`).

On shutdown (SIGINT/SIGTERM) the arm is stopped in ``finally`` (``servoStop``,
``stopScript``, directly through ur_rtde).
"""

import os
import sys

from geometry_msgs.msg import WrenchStamped
from lifespan_interfaces.srv import ResetEpisode, StepEpisode
from lifespan_sim.hardware.arm import RobotFault, UrArm
from lifespan_sim.hardware.envelope import SafetyEnvelope, shipped_envelope
from lifespan_sim.sim_node import fill_step_response
from lifespan_sim.sim_parameters import HARDWARE_PARAMETERS
from lifespan_sim.tasks import task_entry
from lifespan_sim.ur5e import JOINTS
from lifespan_tools import base_node, discovery
from lifespan_tools.guard import CallbackGuard
from lifespan_tools.messages import state_message, STATE_TYPES
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger


class HardwareNode(Node):
    """ROS adapter of the hardware task (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('hardware_node', **kwargs)
        p = base_node.declare(self, HARDWARE_PARAMETERS)
        allowed, exposure = discovery.network_exposure(os.environ, p['network_waiver'])
        if not allowed:
            raise ValueError(exposure)
        (self.get_logger().warning if exposure.startswith('WAIVER') else
         self.get_logger().info)(exposure)
        self.task, entry = p['task'], task_entry(p['task'])
        self._state, self.hw = entry.state, entry.hardware_side()
        envelope = SafetyEnvelope.from_yaml(p['envelope_file'] or shipped_envelope())
        self.why, self.service = '', None
        if p['fake_robot']:
            self.service = self._dry_run(p, envelope)
        elif not p['robot_ip']:
            # Started with no arguments: no robot to drive; reset and step say why.
            self.why = 'no robot configured: set robot_ip and calibration_file ' \
                '(or fake_robot:=true for a dry run)'
            self.get_logger().error(self.why + '; reset and step answer success=false')
        else:
            if not p['calibration_file']:
                raise ValueError('set calibration_file (%s)' % self.hw.calibration_name)
            import rtde_control
            import rtde_receive
            from lifespan_sim.hardware.perception import RealSenseColor
            calibration = self.hw.load_calibration(p['calibration_file'])
            arm = UrArm(rtde_control.RTDEControlInterface(p['robot_ip']),
                        rtde_receive.RTDEReceiveInterface(p['robot_ip']), envelope)
            self.arm = arm
            self.service = self.hw.make_service(arm, RealSenseColor(), calibration, p['tool'])
        self.guard = CallbackGuard(self.get_logger())
        self.wrench_pub = self.create_publisher(WrenchStamped, '~/wrench', 10)
        self.joint_pub = self.create_publisher(JointState, '~/joint_states', 10)
        self.state_pub = self.create_publisher(STATE_TYPES[self._state.kind],
                                               self._state.topic, 10)
        self.create_service(ResetEpisode, 'reset', self.guard.service(self._on_reset))
        self.create_service(StepEpisode, 'step', self.guard.service(self._on_step))
        self.create_service(Trigger, '~/clear_fault', self.guard.service(self._on_clear))
        self.get_logger().info('hardware_node serving %s (%s)' % (
            self.task, 'dry run: fake robot, synthetic camera' if p['fake_robot'] else
            p['robot_ip'] or 'no robot'))

    def _dry_run(self, p, envelope):
        """Return the service over the ur_rtde model and a synthetic scene, calibrated."""
        self.fake, scene, calibration = self.hw.dry_run(p['tool'])
        scene.attach(self.fake)
        self.scene = scene
        arm = UrArm(self.fake.control(), self.fake.receive(), envelope, clock=self.fake.clock)
        self.arm = arm
        return self.hw.make_service(arm, scene.source(), calibration, p['tool'])

    def _on_reset(self, request, response):
        if self.service is None:
            response.success, response.message = False, self.why
            return response
        reply = self.service.reset(int(request.seed))
        response.success, response.message = bool(reply.success), str(reply.message)
        response.observation = [float(v) for v in reply.observation]
        response.robot_fault = bool(reply.robot_fault)
        response.start_refused = bool(reply.start_refused)
        if not reply.success:
            self.get_logger().error(reply.message)
        return response

    def _on_clear(self, request, response):
        if self.service is None:
            response.success, response.message = False, self.why
            return response
        ok, message = self.service.clear_fault()
        response.success, response.message = bool(ok), str(message)
        (self.get_logger().info if ok else self.get_logger().error)(message)
        return response

    def _on_step(self, request, response):
        if self.service is None:
            response.success, response.message = False, self.why
            return response
        reply = self.service.step(list(request.action))
        if not fill_step_response(reply, response, bool(request.flat_loads)):
            self.get_logger().error(reply.message)
            return response
        stamp = self.get_clock().now().to_msg()
        ws = WrenchStamped(wrench=response.ee_wrench)
        ws.header.stamp, ws.header.frame_id = stamp, 'tcp'
        self.wrench_pub.publish(ws)
        try:
            q = self.service.joint_positions()
        except RobotFault as exc:       # the step is done; the joint angles are not
            self.get_logger().warning('no joint states: %s' % exc)
        else:
            js = JointState(name=list(JOINTS), position=[float(v) for v in q])
            js.header.stamp = stamp
            self.joint_pub.publish(js)
        self.state_pub.publish(state_message(
            self._state.kind, self._state.names, self.service.task.state(reply.observation),
            'base', stamp))
        return response

    def destroy_node(self):
        """Stop the arm, then destroy the node."""
        if self.service is not None:
            self.service.close()            # UrArm.stop: each call tried, never raises
        return super().destroy_node()


def waiver_given(argv) -> bool:
    """Return whether the command line sets a non-empty ``network_waiver``."""
    return any(a.startswith('network_waiver:=') and a.split(':=', 1)[1].strip(' \'"')
               for a in argv) or any(a.startswith('--params-file') or a == '--params-file'
                                     for a in argv)


def main(args=None) -> int:
    """Serve until shut down; the arm is stopped in ``finally``. Bad parameters: exit 2."""
    # Refused before the context starts: a context on a network-wide range would already
    # announce itself there (a waiver in a parameters file is read by the node itself).
    allowed, exposure = discovery.network_exposure(os.environ)
    if not allowed and not waiver_given(sys.argv if args is None else args):
        print('hardware_node: %s' % exposure, file=sys.stderr)
        return 2

    def stop_arm(node):                     # the deadline's last resort: the arm halts
        if node.service is not None:
            node.service.arm.stop()
    return base_node.main(HardwareNode, args, last_resort=stop_arm,
                          bad_input=base_node.BAD_INPUT + (RobotFault, RuntimeError))


if __name__ == '__main__':
    sys.exit(main())
