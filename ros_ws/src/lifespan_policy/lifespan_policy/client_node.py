"""
client_node: what the policy-side nodes share as clients of the graph (not a node itself).

``learner_node`` and ``policy_node`` both drive the robot node (``sim_node`` or
``hardware_node``) through its ``reset`` / ``step`` services and may ask ``fea_node``'s
``estimate_rul``; ``lifespan-trial`` does the same from a plain node. What they share is
here: the graph parameters and their declaration, :class:`RosTransport` (the service
calls of :class:`~lifespan_policy.graph_env.GraphTaskEnv`, with timeouts and retries),
:func:`graph_env`, the spin thread that is joined before exit, and :func:`run_node`.
"""

import sys
import threading
import time

from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
from lifespan_policy.graph_env import GraphTaskEnv, StepResult, TransportError
from lifespan_policy.train import task_measure_function, TrainConfig
from lifespan_policy.wrappers import LifespanInfo
from lifespan_sim.tasks import task_names
from lifespan_tools.guard import call
from lifespan_tools.messages import get_history, set_history
from lifespan_tools.shutdown import exit_deadline, spin_until_shutdown
import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

#: parameters of every node that talks to the robot and FEA nodes: default, description,
#: (low, high) for numbers.
GRAPH_PARAMETERS = {
    'task': (TrainConfig.task, "object_moving | door_opening (the robot node's task)", None),
    'tool': (TrainConfig.tool, "tool id or YAML path sent to estimate_rul (the robot node's "
             'tool)', None),
    'reset_service': ('reset', "the robot node's reset service", None),
    'step_service': ('step', "the robot node's step service", None),
    'rul_service': ('estimate_rul', "fea_node's estimate_rul service", None),
    'service_timeout_s': (30.0, 'timeout of one service call (s)', (0.01, 3600.0)),
    'retries': (2, 'retries of reset and estimate_rul after a timeout (step: none)', (0, 10)),
    'wait_for_services_s': (30.0, 'how long to wait for the services at start (s)',
                            (0.0, 3600.0)),
}


def declare(node: Node, table) -> dict:
    """Declare read-only parameters from a table; return their values."""
    for name, (default, text, bounds) in table.items():
        descriptor = ParameterDescriptor(description=text, read_only=True)
        if bounds is not None and isinstance(default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(bounds[0]), to_value=float(bounds[1]))]
        elif bounds is not None:
            descriptor.integer_range = [IntegerRange(
                from_value=int(bounds[0]), to_value=int(bounds[1]), step=1)]
        node.declare_parameter(name, default, descriptor)
    return {name: node.get_parameter(name).value for name in table}


class RosTransport:
    """
    The transport of :class:`GraphTaskEnv` over the robot node's and fea_node's services.

    :param node: the node that owns the clients (spun elsewhere).
    :param p: the :data:`GRAPH_PARAMETERS` values.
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


class ThreadedSpin:
    """
    Spin nodes (of one context) on a SingleThreadedExecutor in a thread until :meth:`close`.

    The thread is joined before the process ends: a daemon thread left inside rclpy's C++
    code while Python finalises is ended by ``pthread_exit`` through a ``noexcept`` frame,
    and the process aborts ("terminate called without an active exception", exit -6).
    """

    def __init__(self, node: Node, *more: Node, period_s: float = 0.1):
        self.executor = SingleThreadedExecutor(context=node.context)
        for each in (node, *more):
            self.executor.add_node(each)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, args=(node.context, period_s),
                                        name='spin', daemon=True)
        self._thread.start()

    def _spin(self, context, period_s: float) -> None:
        spin_until_shutdown(lambda t: self.executor.spin_once(timeout_sec=t),
                            lambda: context.ok() and not self._stop.is_set(), period_s)

    def close(self, timeout_s: float = 10.0) -> None:
        """Stop the thread, join it (up to ``timeout_s``) and shut the executor down."""
        self._stop.set()
        self._thread.join(timeout_s)
        self.executor.shutdown()


def spin_in_thread(node: Node) -> ThreadedSpin:
    """Spin ``node`` in a thread (see :class:`ThreadedSpin`); ``close()`` it when done."""
    return ThreadedSpin(node)


def run_node(node_cls, work, args=None) -> int:
    """Create a node, spin it in a thread, run ``work(node)`` here; return an exit code."""
    rclpy.init(args=args)
    exit_deadline(rclpy.ok, name=node_cls.__name__)
    node, spinner, rc = None, None, 0
    try:
        node = node_cls()
        spinner = spin_in_thread(node)
        work(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 0                              # shut down on request (SIGINT / SIGTERM)
    except (ValueError, TransportError, OSError, ParameterException) as exc:
        if node is not None and not node.context.ok():
            rc = 0                          # the wait ended because of the shutdown
        else:
            print('%s: %s' % (node_cls.__name__, exc), file=sys.stderr)
            rc = 2
    finally:
        if spinner is not None:
            spinner.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return rc
