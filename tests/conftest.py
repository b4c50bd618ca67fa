"""Shared fixtures: a private rclpy Context per test."""

import pytest


@pytest.fixture
def ros_context():
    """Yield an initialised private rclpy Context and shut it down afterwards."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
