"""
What every node of the graph shares: parameters declared from a table, and one ``main``.

The package's one adapter module (the only one that imports rclpy): the nodes' cores stay
free of it, and each node's ``main`` is :func:`main` with its class.

- :func:`declare`: read-only ROS parameters from a table of
  :class:`lifespan_tools.params.Param` (description, range, choices), checked.
- :func:`main`: ``rclpy.init``, the exit deadline, the node, then either serving it until
  shutdown (sim_node, hardware_node, fea_node) or running its work with the node spun in
  a thread (learner_node, policy_node), and the same exits: 0 on a shutdown request, 2
  with one line for a bad parameter or input, the node destroyed and the context shut
  down in every case.
"""

import sys
import threading
from typing import Callable, Optional, Sequence, Tuple

from lifespan_tools.params import check, Param
from lifespan_tools.shutdown import exit_deadline, serve, spin_until_shutdown
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

#: what a node's construction or work raises for a bad parameter or input: exit 2
BAD_INPUT: Tuple[type, ...] = (ValueError, OSError, ParameterException)


def declare(node, params: Sequence[Param]) -> dict:
    """
    Declare parameters from a table (read-only unless the Param says not); return values.

    ValueError names every value a parameter does not allow (its bounds or choices).
    """
    for p in params:
        descriptor = ParameterDescriptor(description=p.description, read_only=p.read_only)
        if p.allowed():
            descriptor.additional_constraints = 'one of: ' + ', '.join(map(str, p.allowed()))
        if p.bounds is not None and isinstance(p.default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(p.bounds[0]), to_value=float(p.bounds[1]))]
        elif p.bounds is not None:
            descriptor.integer_range = [IntegerRange(
                from_value=int(p.bounds[0]), to_value=int(p.bounds[1]), step=1)]
        node.declare_parameter(p.name, p.default, descriptor)
    values = {p.name: node.get_parameter(p.name).value for p in params}
    check(params, values)
    return values


class ThreadedSpin:
    """
    Spin nodes (of one context) on a SingleThreadedExecutor in a thread until :meth:`close`.

    The thread is joined before the process ends: a daemon thread left inside rclpy's C++
    code while Python finalises is ended by ``pthread_exit`` through a ``noexcept`` frame,
    and the process aborts ("terminate called without an active exception", exit -6).
    """

    def __init__(self, node, *more, period_s: float = 0.1):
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


def spin_in_thread(node) -> ThreadedSpin:
    """Spin ``node`` in a thread (see :class:`ThreadedSpin`); ``close()`` it when done."""
    return ThreadedSpin(node)


def main(node_cls, args=None, work: Optional[Callable] = None,
         bad_input: Tuple[type, ...] = BAD_INPUT,
         last_resort: Optional[Callable] = None,
         on_exit: Optional[Callable] = None) -> int:
    """
    Run one node as a process; return its exit code.

    :param node_cls: the node's class, built with no arguments.
    :param args: rclpy's arguments (None: the process's).
    :param work: None: serve the node until shut down; else ``work(node)`` runs here with
        the node spun in a thread, and the process ends when it returns.
    :param bad_input: exceptions that mean a bad parameter or input: one line, exit 2.
    :param last_resort: ``last_resort(node)`` if the exit deadline is reached (e.g. stop
        the arm).
    :param on_exit: ``on_exit(node, rc)`` once the context is shut down, if the node was
        built.
    """
    rclpy.init(args=args)
    holder = {'node': None}
    exit_deadline(rclpy.ok, name=node_cls.__name__, last_resort=None if last_resort is None
                  else (lambda: holder['node'] is not None and last_resort(holder['node'])))
    node, spinner, rc = None, None, 0
    try:
        node = holder['node'] = node_cls()
        if work is None:
            serve(node, rclpy.get_global_executor())
        else:
            spinner = spin_in_thread(node)
            work(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        rc = 0                              # shut down on request (SIGINT / SIGTERM)
    except bad_input as exc:
        if node is not None and not node.context.ok():
            rc = 0                          # a wait ended because of the shutdown
        else:
            print('%s: %s' % (node_cls.__name__, exc), file=sys.stderr)
            rc = 2
    finally:
        if spinner is not None:
            spinner.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if on_exit is not None and node is not None:
        on_exit(node, rc)
    return rc
