"""
Last-resort guards for node callbacks, and a service call that waits without spinning.

A service or parameter callback that raises takes the executor down with it, and the
node stops serving everyone. :class:`CallbackGuard` wraps each callback: an exception
the core did not turn into a reply is logged with its traceback (once per callback and
exception type, then as one line) and answered with ``success=false`` and the reason.
Nothing here imports rclpy; the node passes its logger and the reply types in.
"""

import threading
import time
import traceback
from typing import Callable, Set, Tuple


class CallbackGuard:
    """
    Wraps a node's callbacks so that no exception escapes them.

    :param logger: the node's logger (``error(str)``).
    """

    def __init__(self, logger):
        self.logger = logger
        self._seen: Set[Tuple[str, str]] = set()
        self._lock = threading.Lock()
        self.failures = 0

    def report(self, where: str, exc: BaseException) -> str:
        """Log ``exc`` raised in ``where`` and return the one-line reason for the reply."""
        key = (where, type(exc).__name__)
        with self._lock:
            first = key not in self._seen
            self._seen.add(key)
            self.failures += 1
        reason = 'internal error in %s: %s: %s' % (where, type(exc).__name__, exc)
        if first:
            self.logger.error('%s\n%s' % (reason, ''.join(
                traceback.format_exception(type(exc), exc, exc.__traceback__))))
        else:
            self.logger.error(reason + ' (traceback logged before)')
        return reason

    def service(self, callback: Callable) -> Callable:
        """Guard a service callback: an exception becomes ``success=false`` + ``message``."""
        where = getattr(callback, '__name__', 'service')

        def guarded(request, response):
            try:
                return callback(request, response)
            except Exception as exc:  # noqa: B902 - last resort: the node must keep serving
                response.success = False
                response.message = self.report(where, exc)
                return response
        return guarded

    def parameters(self, callback: Callable, result_type: type) -> Callable:
        """Guard an on-set-parameters callback: an exception refuses the change."""
        where = getattr(callback, '__name__', 'parameters')

        def guarded(params):
            try:
                return callback(params)
            except Exception as exc:  # noqa: B902 - last resort: refuse, keep serving
                return result_type(successful=False, reason=self.report(where, exc))
        return guarded

    def action(self, callback: Callable, on_error: Callable[[str], None] = None) -> Callable:
        """Guard a callback with no reply (post-set, timer): log, then ``on_error(reason)``."""
        where = getattr(callback, '__name__', 'callback')

        def guarded(*args):
            try:
                return callback(*args)
            except Exception as exc:  # noqa: B902 - last resort: log, keep serving
                reason = self.report(where, exc)
                if on_error is not None:
                    on_error(reason)
                return None
        return guarded


#: how often a waiting call looks whether its context was shut down (s)
_SLICE_S = 0.1


def call(client, request, timeout_s: float = 60.0):
    """
    Call a service from outside the executor's thread and wait for the reply.

    The executor spins elsewhere (its own thread); this waits on the future, so the
    per-call cost stays flat (``spin_until_future_complete`` per call does not,
    ros2/rclpy#1374). Raises TimeoutError naming the service when no reply comes.
    """
    future = client.call_async(request)
    done = threading.Event()
    future.add_done_callback(lambda _: done.set())
    deadline = time.monotonic() + timeout_s
    # Waits in slices so that a shutdown of the client's context ends the wait at once
    # instead of after the whole timeout (the orchestrator stops a graph within 5 s).
    while not done.wait(min(_SLICE_S, max(deadline - time.monotonic(), 0.0))):
        if not client.context.ok():
            client.remove_pending_request(future)
            raise TimeoutError('no reply from %s: shut down' % client.srv_name)
        if time.monotonic() >= deadline:
            client.remove_pending_request(future)
            raise TimeoutError('no reply from %s within %g s' % (client.srv_name, timeout_s))
    return future.result()
