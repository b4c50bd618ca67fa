"""
client_node: what the policy-side nodes share as clients of the graph (not a node itself).

``learner_node`` and ``policy_node`` both drive the robot node (``sim_node`` or
``hardware_node``) through its ``reset`` / ``step`` services and may ask ``fea_node``'s
``estimate_rul``; ``lifespan-trial`` does the same from a plain node. What they share is
here: :class:`RosTransport` (the service calls of
:class:`~lifespan_policy.graph_env.GraphTaskEnv`, with timeouts and retries) and
:func:`graph_env`. The parameters are declared from :mod:`lifespan_policy.parameters`,
and every node's ``main`` is :func:`lifespan_tools.base_node.main`.
"""

import time

from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
from lifespan_policy.graph_env import GraphTaskEnv, StepResult, TransportError
from lifespan_policy.train import task_measure_function
from lifespan_policy.wrappers import LifespanInfo
from lifespan_sim.tasks import task_names
from lifespan_tools.guard import call
from lifespan_tools.messages import get_history, set_history
import numpy as np
from rclpy.node import Node


class RosTransport:
    """
    The transport of :class:`GraphTaskEnv` over the robot node's and fea_node's services.

    :param node: the node that owns the clients (spun elsewhere).
    :param p: the values of :data:`lifespan_policy.parameters.GRAPH_PARAMETERS`.
    """

    def __init__(self, node: Node, p: dict):
        self.node = node
        self.tool = str(p['tool'])
        self.timeout_s = float(p['service_timeout_s'])
        self.retries = int(p['retries'])
        self.reset_client = node.create_client(ResetEpisode, p['reset_service'])
        self.step_client = node.create_client(StepEpisode, p['step_service'])
        self.rul_client = node.create_client(EstimateRul, p['rul_service'])
        self.calls = 0
        self._warned_map = False

    def wait(self, timeout_s: float, rul: bool = True) -> None:
        """Wait for the services; TransportError naming the missing ones (or a shutdown)."""
        clients = [self.reset_client, self.step_client] + ([self.rul_client] if rul else [])
        deadline = time.monotonic() + timeout_s
        while True:
            if not self.node.context.ok():
                raise TransportError('shut down while waiting for the services')
            try:
                missing = [c.srv_name for c in clients if not c.service_is_ready()]
            except Exception as exc:  # noqa: B902 - rclpy's error once the context is gone
                if self.node.context.ok():
                    raise
                raise TransportError('shut down while waiting for the services') from exc
            if not missing:
                return
            if time.monotonic() >= deadline:
                raise TransportError('no service %s after %g s' % (', '.join(missing),
                                                                   timeout_s))
            time.sleep(0.05)

    def _call(self, client, request, retries: int):
        for attempt in range(retries + 1):
            self.calls += 1
            try:
                return call(client, request, self.timeout_s)
            except TimeoutError as exc:
                last = exc
                self.node.get_logger().warning('%s (attempt %d of %d)' % (
                    exc, attempt + 1, retries + 1))
        raise TransportError(str(last))

    def reset(self, seed: int):
        reply = self._call(self.reset_client, ResetEpisode.Request(seed=int(seed)),
                           self.retries)
        if not reply.success:
            raise TransportError('reset refused: %s' % reply.message, reply.robot_fault,
                                 reply.start_refused)
        return np.asarray(reply.observation, dtype=float)

    def step(self, action) -> StepResult:
        request = StepEpisode.Request(action=[float(a) for a in action], flat_loads=True)
        reply = self._call(self.step_client, request, 0)
        if not reply.success and not reply.envelope_stop:
            raise TransportError('step refused: %s' % reply.message, reply.robot_fault)
        f, t = reply.ee_wrench.force, reply.ee_wrench.torque
        try:            # a step may record no loads (hardware_node has no contact sensing)
            loads = get_history(reply, 'loads', min_samples=0)
        except ValueError as exc:
            raise TransportError('the step reply has malformed loads: %s' % exc) from exc
        return StepResult(np.asarray(reply.observation, dtype=float), float(reply.task_reward),
                          bool(reply.terminated), bool(reply.truncated),
                          bool(reply.task_success), loads,
                          np.array([f.x, f.y, f.z, t.x, t.y, t.z], dtype=float),
                          float(reply.peak_force_n), str(reply.envelope_stop),
                          bool(reply.robot_fault))

    def estimate_rul(self, history) -> float:
        """Return the RUL; ValueError (refused, or no reply after the retries)."""
        request = EstimateRul.Request(tool=self.tool)
        set_history(request, 'history', history, nested=False)
        try:
            reply = self._call(self.rul_client, request, self.retries)
        except TransportError as exc:
            raise ValueError('estimate_rul: %s' % exc) from exc
        if not reply.success:
            raise ValueError('estimate_rul refused: %s' % reply.message)
        if len(reply.element_damage) and not self._warned_map:
            self._warned_map = True
            self.node.get_logger().warning(
                'fea_node returns full damage maps (full_damage_map true): every RUL costs '
                'a rainflow count per element; the learner needs the RUL only')
        return float(reply.rul)


def graph_env(node: Node, p: dict, estimator=True, log=None):
    """Return ``LifespanInfo(GraphTaskEnv)`` over the services, and its transport."""
    if p['task'] not in task_names():
        raise ValueError('task must be one of %s, got %r' % (task_names(), p['task']))
    transport = RosTransport(node, p)
    env = LifespanInfo(GraphTaskEnv(p['task'], transport),
                       transport.estimate_rul if estimator else None, log,
                       measure=task_measure_function(p['task']))
    return env, transport
