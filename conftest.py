"""
The whole suite's rule: DDS discovery stays on the host.

Every context the suite starts, in this process or in a child that inherits its
environment, discovers only this host (``LOCALHOST``, no static peers): the variables are
set before any test runs, and :func:`_host_only_contexts` makes a context that would reach
beyond the host fail at its ``init`` instead of sending a packet.
"""

import os

from lifespan_tools import discovery
import pytest

os.environ.update(discovery.graph_environment())


def _host_only_init(original):
    def init(self, *args, **kwargs):
        host_only, why = discovery.reach(os.environ)
        if not host_only:
            raise RuntimeError('a test started a ROS context that discovers beyond the host '
                               '(%s)' % why)
        return original(self, *args, **kwargs)
    init.__wrapped__ = original
    return init


@pytest.fixture(autouse=True, scope='session')
def _host_only_contexts():
    """Refuse, for the whole session, any rclpy context that would discover the network."""
    from rclpy.context import Context
    original = Context.init
    Context.init = _host_only_init(original)
    try:
        yield
    finally:
        Context.init = original
