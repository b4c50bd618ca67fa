"""
sim_node: the simulated robot behind the ``reset`` / ``step`` services.

A thin adapter over :class:`~lifespan_sim.sim_service.SimService`: requests become core
calls and replies become messages, every float converted explicitly. Each step publishes
the flange wrench (``~/wrench``, frame ``flange``), the joint states (``~/joint_states``),
the task's state and the step's tool loads (``~/tool_loads``). The task's state is the
object pose (``~/object_pose``, Object-Moving) or the door and handle angles
(``~/door_state``, a JointState with ``door_hinge`` and ``door_handle``, Door-Opening).
"""

import os
import sys

from geometry_msgs.msg import Vector3, Wrench, WrenchStamped
from lifespan_interfaces.msg import LoadSamples
from lifespan_interfaces.srv import ResetEpisode, StepEpisode
from lifespan_sim.sim_parameters import sim_config, sim_node_parameters, TASK
from lifespan_sim.sim_service import SimService
from lifespan_sim.tasks import task_entry
from lifespan_sim.ur5e import JOINTS
from lifespan_tools import base_node
from lifespan_tools.guard import CallbackGuard
from lifespan_tools.messages import history_to_msgs, set_history, state_message, STATE_TYPES
from lifespan_tools.tool import load_tool
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool


def fill_step_response(reply, response, flat_loads: bool = False) -> bool:
    """
    Copy a :class:`~lifespan_sim.sim_service.StepReply` into a StepEpisode response.

    The loads go in the flat ``loads_*`` fields, and in ``loads`` too unless ``flat_loads``
    (the request's choice).
    """
    response.success, response.message = bool(reply.success), str(reply.message)
    response.robot_fault = bool(reply.robot_fault)
    response.peak_force_n = float(reply.peak_force_n)
    response.envelope_stop = str(getattr(reply, 'envelope_stop', ''))
    if not reply.success and not response.envelope_stop:
        return False
    response.observation = [float(v) for v in reply.observation]
    response.task_reward = float(reply.task_reward)
    response.terminated = bool(reply.terminated)
    response.truncated = bool(reply.truncated)
    response.task_success = bool(reply.task_success)
    set_history(response, 'loads', reply.loads, nested=not flat_loads)
    w = [float(v) for v in reply.wrench]
    response.ee_wrench = Wrench(force=Vector3(x=w[0], y=w[1], z=w[2]),
                                torque=Vector3(x=w[3], y=w[4], z=w[5]))
    return True


class SimNode(Node):
    """ROS adapter of the simulated task (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('sim_node', **kwargs)
        task = base_node.declare(self, [TASK])['task']     # the rest depend on it
        entry = task_entry(task)
        self.task, env_cls = task, entry.env_class()
        p = base_node.declare(self, sim_node_parameters(entry)[1:])
        self._config_for = sim_config(entry, p)
        self._env_cls, self._gui = env_cls, bool(p['gui'])
        if p['gui'] and not os.environ.get('DISPLAY'):
            raise ValueError('gui=true needs a display (DISPLAY is not set)')
        self.guard = CallbackGuard(self.get_logger())
        self.sim = SimService(None, seed=int(p['seed']))
        problem = self._check_tool(p['tool']) or self._use_tool(p['tool'])
        if problem:
            self.sim.use(None, problem + '; set the tool parameter to a usable tool')
            self.get_logger().error('%s; reset answers success=false until the tool '
                                    'parameter is set to a usable tool' % problem)
        self.add_on_set_parameters_callback(
            self.guard.parameters(self._on_set_parameters, SetParametersResult))
        self.add_post_set_parameters_callback(
            self.guard.action(self._after_set_parameters, self._no_env))
        self.wrench_pub = self.create_publisher(WrenchStamped, '~/wrench', 10)
        self.joint_pub = self.create_publisher(JointState, '~/joint_states', 10)
        self._state = entry.state
        self.state_pub = self.create_publisher(STATE_TYPES[entry.state.kind],
                                               entry.state.topic, 10)
        self.loads_pub = self.create_publisher(LoadSamples, '~/tool_loads', 10)
        if p['tool_broken_topic']:
            self.create_subscription(
                Bool, p['tool_broken_topic'], self._on_tool_broken,
                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_service(ResetEpisode, 'reset', self.guard.service(self._on_reset))
        self.create_service(StepEpisode, 'step', self.guard.service(self._on_step))
        self.get_logger().info('sim_node serving: %s with %s' % (
            task, p['tool'] if self.env is not None else 'no usable tool'))

    @property
    def env(self):
        """Return the task environment in use (None while no usable tool is set)."""
        return self.sim.env

    def _check_tool(self, tool) -> str:
        """Return '' if ``tool`` can be used by the task, else the reason (nothing built)."""
        if not isinstance(tool, str):
            return 'tool must be a string (a built-in id or a tool YAML path)'
        try:
            self._config_for(tool)        # the task's own checks (e.g. Tool4 on the door)
            load_tool(tool)
        except (ValueError, OSError) as exc:       # ToolFileError is a ValueError
            return 'tool %r cannot be used: %s' % (tool, exc)
        return ''

    def _use_tool(self, tool: str) -> str:
        """
        Build the task with ``tool`` and swap it in; return '' or the reason it failed.

        The new environment is built completely before the swap, and the swap holds the
        service's lock, so a request sees either the old tool or the new one.
        """
        try:
            env = self._env_cls(self._config_for(tool), gui=self._gui)
        except (ValueError, OSError, RuntimeError) as exc:
            return 'tool %r cannot be used: %s' % (tool, exc)
        old = self.sim.use(env)
        if old is not None:
            old.close()
        return ''

    def _no_env(self, reason: str) -> None:
        old = self.sim.use(None, reason + '; set the tool parameter to a usable tool')
        if old is not None:
            old.close()

    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate only: nothing changes unless every parameter of the request is valid."""
        for param in params:
            if param.name != 'tool':
                return SetParametersResult(successful=False,
                                           reason='%s is read-only' % param.name)
            problem = self._check_tool(param.value)
            if problem:
                return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    def _after_set_parameters(self, params) -> None:
        """Apply a tool change once the set has succeeded (the parameter reads it now)."""
        for param in params:
            if param.name == 'tool':
                problem = self._use_tool(param.value)
                if problem:
                    self._no_env(problem)
                    self.get_logger().error(problem)
                else:
                    self.get_logger().info('tool is now %s (any episode in progress ended)'
                                           % param.value)

    def _on_tool_broken(self, msg) -> None:
        if bool(msg.data) != self.sim.tool_broken:
            self.get_logger().warning('the tool is %s (from the next episode on)'
                                      % ('broken' if msg.data else 'mended'))
        self.sim.tool_broken = bool(msg.data)

    def _on_reset(self, request, response):
        ok, message, obs = self.sim.reset(int(request.seed))
        response.success, response.message = bool(ok), str(message)
        response.observation = [float(v) for v in obs]
        return response

    def _on_step(self, request, response):
        reply = self.sim.step(list(request.action))
        if not fill_step_response(reply, response, bool(request.flat_loads)):
            return response
        try:
            self._publish(response, reply.loads)
        except Exception as exc:  # noqa: B902 - the step happened: its reply must go out
            response.message = 'the step succeeded, publishing its topics failed: %s' \
                % self.guard.report('publish', exc)
        return response

    def _publish(self, response, history) -> None:
        """Publish the step's topics, each only when someone listens (0.4 ms a step)."""
        stamp = self.get_clock().now().to_msg()
        if self.wrench_pub.get_subscription_count():
            ws = WrenchStamped(wrench=response.ee_wrench)
            ws.header.stamp, ws.header.frame_id = stamp, 'flange'
            self.wrench_pub.publish(ws)
        env = self.env
        if self.joint_pub.get_subscription_count():
            js = JointState(name=list(JOINTS),
                            position=[float(q) for q in env.robot.joint_positions()])
            js.header.stamp = stamp
            self.joint_pub.publish(js)
        if self.state_pub.get_subscription_count():
            self.state_pub.publish(state_message(
                self._state.kind, self._state.names, env.task.state(response.observation),
                'world', stamp))
        if self.loads_pub.get_subscription_count():
            loads = LoadSamples(samples=response.loads or history_to_msgs(history))
            loads.header.stamp, loads.header.frame_id = stamp, 'tool'
            self.loads_pub.publish(loads)

    def destroy_node(self):
        """Close the simulator, then destroy the node."""
        old = self.sim.use(None, 'the node is shutting down')
        if old is not None:
            old.close()
        return super().destroy_node()


def main(args=None) -> int:
    """Run sim_node until shut down; a bad parameter: one line, exit 2."""
    return base_node.main(SimNode, args)


if __name__ == '__main__':
    sys.exit(main())
