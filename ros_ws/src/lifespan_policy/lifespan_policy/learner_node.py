"""
learner_node: SAC with the lifespan reward, trained through the graph.

It drives the robot node (``sim_node`` or ``hardware_node``) through its ``reset`` /
``step`` services and asks ``fea_node``'s ``estimate_rul`` for each episode's RUL, through
:class:`~lifespan_policy.graph_env.GraphTaskEnv`. Everything else is the in-process run of
:func:`lifespan_policy.runner.run`: the same SAC, lifespan replay buffer, checkpoints,
``--resume``, episode CSV and tensorboard scalars.

Service calls are made from the training thread, never from a callback: the node is spun by
an executor in its own thread, and each call waits on its future with a timeout
(:func:`lifespan_tools.guard.call`; no ``spin_until_future_complete``, whose per-call cost
grows over a run, ros2/rclpy#1374). ``reset`` and ``estimate_rul`` are retried up to
``retries`` times after a timeout; ``step`` is never retried (it moves the robot), so a lost
step ends its episode, which is marked and gets no life reward.

The node trains to ``timesteps`` (or ``episodes``), writes its last checkpoint and exits.
``fea_node`` should run its fast path (``full_damage_map`` false, its default): the learner
needs the RUL only, and warns once if the reply carries a damage map.
"""

import sys
import threading
import time

from lifespan_interfaces.srv import EstimateRul, ResetEpisode, StepEpisode
from lifespan_policy.graph_env import GraphTaskEnv, StepResult, TransportError
from lifespan_policy.runner import DEFAULT_CHECKPOINT_EVERY, DEFAULT_TIMESTEPS
from lifespan_policy.train import METHODS, TASK_MEASURES, TASKS, TrainConfig
from lifespan_policy.wrappers import LifespanInfo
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

_D = TrainConfig()
LEARNER_PARAMETERS = {
    'method': (_D.method, 'ours | baseline | static | torque', None),
    'seed': (_D.seed, 'seeds SAC, torch and the episodes', (0, 2 ** 31 - 1)),
    'timesteps': (DEFAULT_TIMESTEPS, 'training steps', (1, 10 ** 9)),
    'episodes': (0, 'also stop after this many episodes (0: no limit)', (0, 10 ** 9)),
    'learning_starts': (_D.learning_starts, 'random steps before the first update',
                        (0, 10 ** 9)),
    'arn_mode': (_D.arn_mode, 'linear (the paper) | log', None),
    'checkpoint_every': (DEFAULT_CHECKPOINT_EVERY, 'episodes between checkpoints',
                         (1, 10 ** 6)),
    'out_dir': ('out/learner', 'run folder: checkpoint.zip, episodes.csv, tb/', None),
    'resume': (False, 'continue from out_dir/checkpoint.zip', None),
    'tensorboard': (False, 'tensorboard scalars to out_dir/tb', None),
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
        if not reply.success:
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
                          float(reply.peak_force_n))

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
    if p['task'] not in TASKS:
        raise ValueError('task must be one of %s, got %r' % (TASKS, p['task']))
    transport = RosTransport(node, p)
    env = LifespanInfo(GraphTaskEnv(p['task'], transport),
                       transport.estimate_rul if estimator else None, log,
                       measure=TASK_MEASURES[p['task']][1])
    return env, transport


class LearnerNode(Node):
    """Parameters, clients and the training run (see the module docstring)."""

    def __init__(self, **kwargs):
        super().__init__('learner_node', **kwargs)
        self.p = declare(self, GRAPH_PARAMETERS)
        self.p.update(declare(self, LEARNER_PARAMETERS))
        p = self.p
        if p['method'] not in METHODS:
            raise ValueError('method must be one of %s, got %r' % (METHODS, p['method']))
        if p['arn_mode'] not in ('linear', 'log'):
            raise ValueError("arn_mode must be 'linear' or 'log', got %r" % p['arn_mode'])
        if not str(p['out_dir']):
            raise ValueError('out_dir must name a folder')
        self.config = TrainConfig(method=p['method'], task=p['task'], tool=p['tool'],
                                  seed=int(p['seed']), learning_starts=int(p['learning_starts']),
                                  arn_mode=p['arn_mode'])
        self.env, self.transport = graph_env(self, p, log=self.get_logger().warning)

    def train(self, progress=sys.stderr):
        """Wait for the services, then train or resume; return the SAC and episode rows."""
        from lifespan_policy.runner import run
        p = self.p
        self.transport.wait(float(p['wait_for_services_s']))
        self.get_logger().info('training %s on %s %s, seed %d, through %s / %s / %s' % (
            p['method'], p['task'], p['tool'], p['seed'], p['reset_service'],
            p['step_service'], p['rul_service']))
        sac, rows = run(self.config, int(p['timesteps']), p['out_dir'],
                        int(p['checkpoint_every']), bool(p['resume']), progress=progress,
                        episodes=int(p['episodes']), tensorboard=bool(p['tensorboard']),
                        env=self.env)
        self.get_logger().info('done: %d episodes, %d timesteps, %d service calls, %d '
                               'episodes without RUL' % (
                                   len(rows), sac.num_timesteps, self.transport.calls,
                                   sac.replay_buffer.failed_values))
        return sac, rows


class ThreadedSpin:
    """
    Spin a node on a SingleThreadedExecutor in a thread until :meth:`close`.

    The thread is joined before the process ends: a daemon thread left inside rclpy's C++
    code while Python finalises is ended by ``pthread_exit`` through a ``noexcept`` frame,
    and the process aborts ("terminate called without an active exception", exit -6).
    """

    def __init__(self, node: Node, period_s: float = 0.1):
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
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


def main(args=None) -> int:
    """Train through the graph until done (see the module docstring)."""
    import torch
    torch.set_num_threads(1)
    return run_node(LearnerNode, lambda node: node.train(), args)


if __name__ == '__main__':
    sys.exit(main())
