"""
Stopping a node whatever happens: a spin loop that wakes up, and an exit deadline.

Once in three outside runs, a sim_node that had served about 1,200 steps was still alive
ten minutes after SIGTERM, while SIGINT ended it at once: rclpy's handler shuts the
context down and wakes the executor, and a node that waits for a wake-up that does not
come never leaves ``rclpy.spin``. On a robot a node that ignores SIGTERM is a safety
problem, so every node's ``main`` does two things (no rclpy here: the callers pass it in):

- :func:`spin_until_shutdown` spins in slices of ``period_s``, so the main thread checks
  the context at least that often and leaves as soon as it is shut down;
- :func:`exit_deadline` watches the context from a daemon thread: once it is shut down,
  the process has ``seconds`` to end on its own; after that ``last_resort()`` runs (e.g.
  hardware_node stops the arm) and the process exits with :data:`EXIT_CODE`, saying so.
"""

import os
import sys
import threading
import time
from typing import Callable, Optional

#: The exit code of a process ended by its deadline.
EXIT_CODE = 3


def spin_until_shutdown(spin_once: Callable[[float], None], context_ok: Callable[[], bool],
                        period_s: float = 0.25) -> None:
    """
    Call ``spin_once(period_s)`` while ``context_ok()``.

    A signal can shut the context down while ``spin_once`` is inside rcl (rclpy then raises
    an RCLError about an invalid guard condition, not ExternalShutdownException): an error
    raised once the context is down is that shutdown, and ends the loop quietly.
    """
    while context_ok():
        try:
            spin_once(period_s)
        except Exception:  # noqa: B902 - rclpy's errors; re-raised unless it is the shutdown
            if context_ok():
                raise
            return


def exit_deadline(context_ok: Callable[[], bool], seconds: float = 15.0,
                  last_resort: Optional[Callable[[], None]] = None, name: str = 'node',
                  poll_s: float = 0.2) -> threading.Thread:
    """
    Start the watcher thread (see the module docstring) and return it.

    :param context_ok: True while the node's context is up.
    :param seconds: how long the process may take to end after the context went down.
    :param last_resort: called before the forced exit (exceptions are printed, not raised).
    """
    def watch():
        while context_ok():
            time.sleep(poll_s)
        time.sleep(seconds)
        print('%s: still running %.0f s after shutdown was requested: forcing the exit'
              % (name, seconds), file=sys.stderr, flush=True)
        if last_resort is not None:
            try:
                last_resort()
            except Exception as exc:  # noqa: B902 - the exit must happen whatever failed
                print('%s: last resort failed: %s' % (name, exc), file=sys.stderr, flush=True)
        os._exit(EXIT_CODE)
    thread = threading.Thread(target=watch, name='exit_deadline', daemon=True)
    thread.start()
    return thread


def serve(node, executor, period_s: float = 0.25) -> None:
    """Spin ``node`` on ``executor`` in slices until the node's context is shut down."""
    executor.add_node(node)
    try:
        spin_until_shutdown(lambda t: executor.spin_once(timeout_sec=t), node.context.ok,
                            period_s)
    finally:
        executor.remove_node(node)
