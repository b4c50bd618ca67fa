"""Real nodes on one executor spinning in a background thread, with a client node."""

import threading

from lifespan_tools.guard import call
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


class Spinning:
    """
    Nodes spun by one SingleThreadedExecutor in a thread, and a client node to call them.

    :param context: the test's private rclpy Context.
    :param nodes: the nodes under test (destroyed by :meth:`close`).
    """

    def __init__(self, context, *nodes):
        self.context = context
        self.nodes = list(nodes)
        self.client_node = Node('test_client', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        for node in self.nodes + [self.client_node]:
            self.executor.add_node(node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def client(self, srv_type, name: str, timeout_s: float = 10.0):
        """Return a client of ``name``, once the service is there."""
        cli = self.client_node.create_client(srv_type, name)
        assert cli.wait_for_service(timeout_sec=timeout_s), 'no service %s' % name
        return cli

    def subscribe(self, msg_type, topic: str) -> list:
        """Return a list that collects every message on ``topic``."""
        seen = []
        self.client_node.create_subscription(msg_type, topic, seen.append, 10)
        return seen

    @staticmethod
    def call(client, request, timeout_s: float = 60.0):
        """Call and wait for the reply (see :func:`lifespan_tools.guard.call`)."""
        return call(client, request, timeout_s)

    def close(self) -> None:
        """Stop spinning and destroy every node."""
        self.executor.shutdown()
        self.thread.join(timeout=10.0)
        for node in self.nodes + [self.client_node]:
            node.destroy_node()
