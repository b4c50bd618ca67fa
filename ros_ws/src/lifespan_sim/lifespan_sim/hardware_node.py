"""
hardware_node: the real UR5e behind the same ``reset`` / ``step`` services as sim_node.

A thin adapter over :class:`~lifespan_sim.hardware.service.HardwareService` (Object-Moving;
Door-Opening is not built yet). The arm is driven through ur_rtde at ``robot_ip`` behind
the safety envelope of ``envelope_file``; the camera is a RealSense colour stream and the
table homography comes from ``calibration_file``. Each step publishes the TCP wrench
(``~/wrench``, frame ``tcp``) and the object's pose (``~/object_pose``, frame ``base``), as
sim_node does; ``~/tool_loads`` stays silent (no contact sensing on the real tool).

``fake_robot:=true`` runs a dry run without hardware: the ur_rtde fake and a synthetic
camera of the table (:mod:`~lifespan_sim.hardware.synthetic`), calibrated at start.

On shutdown (SIGINT/SIGTERM) the arm is stopped in ``finally`` (``servoStop``,
``stopScript``, directly through ur_rtde).
"""

import pathlib
import sys

from geometry_msgs.msg import Point, PoseStamped, WrenchStamped
from lifespan_interfaces.srv import ResetEpisode, StepEpisode
from lifespan_sim.hardware.arm import RobotFault, UrArm
from lifespan_sim.hardware.envelope import SafetyEnvelope
from lifespan_sim.hardware.perception import TablePlane
from lifespan_sim.hardware.service import HardwareObjectMovingConfig, HardwareService
from lifespan_sim.sim_node import fill_step_response
from lifespan_tools.guard import CallbackGuard
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def shipped_envelope() -> pathlib.Path:
    """Return ``config/safety_envelope.yaml``: the installed one, else the source tree's."""
    here = pathlib.Path(__file__).resolve()
    # <prefix>/lib/pythonX.Y/site-packages/lifespan_sim/hardware_node.py
    installed = here.parents[4] / 'share' / 'lifespan_sim' / 'config' / 'safety_envelope.yaml'
    return installed if installed.exists() else here.parents[1] / 'config' / \
        'safety_envelope.yaml'


class HardwareNode(Node):
    """ROS adapter of the hardware task (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('hardware_node', **kwargs)
        ro = {'read_only': True}
        for name, default, text in (
                ('task', 'object_moving', 'object_moving (door_opening: not built yet)'),
                ('tool', 'tool1', 'the mounted tool (for the record)'),
                ('robot_ip', '', 'the UR controller address'),
                ('fake_robot', False, 'dry run: ur_rtde fake and a synthetic camera'),
                ('envelope_file', '', "safety envelope YAML ('' = the shipped one)"),
                ('calibration_file', '', 'table homography JSON (TablePlane.save)')):
            self.declare_parameter(name, default, ParameterDescriptor(description=text, **ro))
        p = {n: self.get_parameter(n).value for n in (
            'task', 'tool', 'robot_ip', 'fake_robot', 'envelope_file', 'calibration_file')}
        if p['task'] != 'object_moving':
            raise ValueError('hardware_node serves object_moving only so far, not %r'
                             % p['task'])
        envelope = SafetyEnvelope.from_yaml(p['envelope_file'] or shipped_envelope())
        if p['fake_robot']:
            from lifespan_sim.hardware.fake_rtde import FakeUr
            from lifespan_sim.hardware.synthetic import SyntheticTable
            self.fake = FakeUr(pose=(0.30, 0.10, 0.20, 3.141592653589793, 0.0, 0.0))
            table = SyntheticTable()
            table.attach(self.fake)
            control, receive, camera = self.fake.control(), self.fake.receive(), table.source()
            plane = TablePlane.calibrate(table.render(), table.board)
        elif not p['robot_ip']:
            # Started with no arguments: no robot to drive; reset and step say why.
            control = None
        else:
            if not p['calibration_file']:
                raise ValueError('set calibration_file (the table homography)')
            plane = TablePlane.load(p['calibration_file'])
            import rtde_control
            import rtde_receive
            from lifespan_sim.hardware.perception import RealSenseColor
            control = rtde_control.RTDEControlInterface(p['robot_ip'])
            receive = rtde_receive.RTDEReceiveInterface(p['robot_ip'])
            camera = RealSenseColor()
        self.why = ''
        if control is None:
            self.service = None
            self.why = 'no robot configured: set robot_ip and calibration_file ' \
                '(or fake_robot:=true for a dry run)'
            self.get_logger().error(self.why + '; reset and step answer success=false')
        else:
            self.service = HardwareService(UrArm(control, receive, envelope), camera, plane,
                                           HardwareObjectMovingConfig())
        self.guard = CallbackGuard(self.get_logger())
        self.wrench_pub = self.create_publisher(WrenchStamped, '~/wrench', 10)
        self.state_pub = self.create_publisher(PoseStamped, '~/object_pose', 10)
        self.create_service(ResetEpisode, 'reset', self.guard.service(self._on_reset))
        self.create_service(StepEpisode, 'step', self.guard.service(self._on_step))
        self.get_logger().info('hardware_node serving object_moving (%s)' % (
            'dry run: fake robot, synthetic camera' if p['fake_robot'] else
            p['robot_ip'] or 'no robot'))

    def _on_reset(self, request, response):
        if self.service is None:
            response.success, response.message = False, self.why
            return response
        ok, message, obs = self.service.reset(int(request.seed))
        response.success, response.message = bool(ok), str(message)
        response.observation = [float(v) for v in obs]
        if not ok:
            self.get_logger().error(message)
        return response

    def _on_step(self, request, response):
        if self.service is None:
            response.success, response.message = False, self.why
            return response
        reply = self.service.step(list(request.action))
        if not fill_step_response(reply, response):
            self.get_logger().error(reply.message)
            return response
        stamp = self.get_clock().now().to_msg()
        ws = WrenchStamped(wrench=response.ee_wrench)
        ws.header.stamp, ws.header.frame_id = stamp, 'tcp'
        self.wrench_pub.publish(ws)
        obs, goal = reply.observation, self.service.goal
        pose = PoseStamped()
        pose.header.stamp, pose.header.frame_id = stamp, 'base'
        pose.pose.position = Point(x=float(obs[2] + goal[0]), y=float(obs[3] + goal[1]),
                                   z=0.0)
        pose.pose.orientation.w = 1.0
        self.state_pub.publish(pose)
        return response

    def destroy_node(self):
        """Stop the arm, then destroy the node."""
        if self.service is not None:
            self.service.close()            # UrArm.stop: each call tried, never raises
        return super().destroy_node()


def main(args=None) -> int:
    """Serve until shut down; the arm is stopped in ``finally``. Bad parameters: exit 2."""
    rclpy.init(args=args)
    node, rc = None, 0
    try:
        node = HardwareNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError, RobotFault, RuntimeError) as exc:
        print('hardware_node: %s' % exc, file=sys.stderr)
        rc = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == '__main__':
    sys.exit(main())
