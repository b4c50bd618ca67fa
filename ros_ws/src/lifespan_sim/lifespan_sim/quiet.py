"""
What pybullet's C code prints, kept out of the project's output.

pybullet prints a "pybullet build time" banner (standard error) when it is first imported,
and ``argv[0]=`` (standard output) at every connect, with C stdio, into the output of
whatever builds an environment (the main job, a script piped into another program).
Python's ``sys.stdout`` and ``sys.stderr`` cannot catch that, so the file descriptors
themselves are redirected, and C's buffers are flushed before they are restored.
"""

import contextlib
import ctypes
import os
import sys
from typing import Sequence


@contextlib.contextmanager
def silent(fds: Sequence[int] = (1,)):
    """Send what C code writes to the file descriptors ``fds`` to /dev/null while inside."""
    libc = ctypes.CDLL(None)
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in fds]
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        for fd in fds:
            os.dup2(devnull, fd)
        yield
    finally:
        libc.fflush(None)
        for fd, keep in zip(fds, saved):
            os.dup2(keep, fd)
            os.close(keep)
        os.close(devnull)


def silent_stdout():
    """Send what C code prints to standard output to /dev/null while inside."""
    return silent((1,))


def import_pybullet():
    """Import pybullet once with its banner silenced; later imports get the same module."""
    if 'pybullet' in sys.modules:
        return sys.modules['pybullet']
    with silent((1, 2)):
        import pybullet
    return pybullet
