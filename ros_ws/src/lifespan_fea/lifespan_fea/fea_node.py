"""
fea_node: the ``estimate_rul`` service (and ``~/record_execution`` for the damage ledger).

A thin adapter: messages become a :class:`~lifespan_tools.history.LoadHistory`, the
:class:`~lifespan_fea.service.RulService` answers, and the answer becomes a message with
every float converted explicitly (a wrong Python type aborts the process with these
wheels). After each answer the damage map is published as a MarkerArray. After each
recorded execution ``~/tool_broken`` (std_msgs/Bool, transient local: a late subscriber
gets the last one) says whether some element's accumulated damage has reached 1: a sim
whose ``tool_broken_topic`` names it breaks its tool from the next episode on.
"""

import dataclasses
import os
import sys
import threading

from geometry_msgs.msg import Point
from lifespan_fea.service import FeaServiceConfig, PARAMETER_RANGES, RulService
from lifespan_interfaces.srv import EstimateRul, RecordExecution
from lifespan_tools import base_node, params
from lifespan_tools.guard import CallbackGuard
from lifespan_tools.history import HistoryError
from lifespan_tools.messages import get_history
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from std_msgs.msg import Bool, ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

#: fea_node's parameters: FeaServiceConfig's fields (descriptions from its docstring,
#: ranges from PARAMETER_RANGES), then the node's own two.
PARAMETERS = params.from_dataclass(FeaServiceConfig, PARAMETER_RANGES) + (
    params.Param('frame_id', 'tool', 'frame of the published damage markers (the tool '
                 'frame)'),
    params.Param('full_damage_map', False, 'fill element_damage and publish markers '
                 '(rainflow on every element: ~0.2 s instead of ~7 ms per request); off = '
                 'fast path'))


def damage_color(value: float, top: float) -> ColorRGBA:
    """Green (no damage) to red (the largest damage of the map)."""
    x = float(np.clip(value / top, 0.0, 1.0)) if top > 0 else 0.0
    return ColorRGBA(r=float(x), g=float(1.0 - x), b=0.0, a=1.0)


class FeaNode(Node):
    """ROS adapter of :class:`RulService`."""

    def __init__(self, **kwargs):
        super().__init__('fea_node', **kwargs)
        p = base_node.declare(self, PARAMETERS)
        config = FeaServiceConfig(**{f.name: p[f.name]
                                     for f in dataclasses.fields(FeaServiceConfig)})
        self.service = RulService(config)
        self.guard = CallbackGuard(self.get_logger())
        self.add_on_set_parameters_callback(
            self.guard.parameters(self._refuse_changes, SetParametersResult))
        self.markers = self.create_publisher(MarkerArray, '~/damage_markers', 1)
        self.tool_broken = self.create_publisher(Bool, '~/tool_broken', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.create_service(EstimateRul, 'estimate_rul', self.guard.service(self._on_estimate))
        self.create_service(RecordExecution, '~/record_execution',
                            self.guard.service(self._on_record))
        self._stop = threading.Event()
        self._warm = None
        if config.precompute_builtin:
            self._warm = threading.Thread(target=self._precompute, daemon=True)
            self._warm.start()
        self.get_logger().info('estimate_rul ready (default tool %s, mesh %.4g m, cache %s)'
                               % (config.tool, config.mesh_size_m, config.cache_path()))

    def _refuse_changes(self, changes) -> SetParametersResult:
        return SetParametersResult(successful=False,
                                   reason='fea_node parameters are read-only; restart it')

    def _precompute(self) -> None:
        try:
            done = self.service.precompute_builtin(self._stop)
            self.get_logger().info('prepared built-in tools: %s' % ', '.join(done))
        except Exception as exc:  # noqa: B902 - a warm-up failure must not kill the node
            self.get_logger().error('precomputing built-in tools failed: %s' % exc)

    @staticmethod
    def _history(request, response, min_samples: int = 2):
        """Parse the request's history, or fill a failed response and return None."""
        try:
            return get_history(request, 'history', min_samples=min_samples)
        except HistoryError as exc:
            response.success, response.message = False, str(exc)
            return None

    def _on_estimate(self, request, response):
        history = self._history(request, response)
        if history is None:
            return response
        full = bool(self.get_parameter('full_damage_map').value)
        reply = self.service.estimate(request.tool, history, full_map=full)
        response.success = bool(reply.success)
        response.message = str(reply.message)
        if reply.success:
            response.rul = float(reply.rul)
            response.max_damage = float(reply.max_damage)
            response.weakest_point = Point(x=float(reply.weakest_point[0]),
                                           y=float(reply.weakest_point[1]), z=0.0)
            response.element_damage = [float(d) for d in reply.element_damage]
            if reply.element_damage and reply.model is not None:
                try:
                    self._publish_markers(reply.model, np.asarray(reply.element_damage))
                except Exception as exc:  # noqa: B902 - the answer stands without markers
                    reason = self.guard.report('damage markers', exc)
                    response.message = '; '.join(m for m in (response.message, reason) if m)
        return response

    def _on_record(self, request, response):
        # An execution with no sensed loads (hardware_node senses none) is recorded too.
        history = self._history(request, response, min_samples=0)
        if history is None:
            return response
        reply = self.service.record(request.tool, history, int(request.execution_id))
        response.success = bool(reply.success)
        response.repeat = bool(reply.repeat)
        response.message = str(reply.message)
        response.executions = int(reply.executions)
        response.episode_rul = float(reply.episode_rul)
        response.accumulated_damage = float(reply.accumulated_damage)
        response.executions_left = float(reply.executions_left)
        response.broken = bool(reply.broken)
        response.weakest_point = Point(x=float(reply.weakest_point[0]),
                                       y=float(reply.weakest_point[1]), z=0.0)
        if reply.success:
            # Before the reply: a client that resets the sim on the reply finds it broken.
            self.tool_broken.publish(Bool(data=bool(reply.broken)))
        return response

    def _publish_markers(self, model, damage: np.ndarray) -> None:
        mesh = model.mesh
        marker = Marker()
        marker.header.frame_id = str(self.get_parameter('frame_id').value)
        marker.header.stamp = self.get_clock().now().to_msg()
        marker.ns = 'damage'
        marker.type = Marker.TRIANGLE_LIST
        marker.action = Marker.ADD
        marker.pose.orientation.w = 1.0
        marker.scale.x = marker.scale.y = marker.scale.z = 1.0
        top = float(damage.max())
        tri = mesh.nodes[mesh.elements[:, :3]]
        marker.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in tri.reshape(-1, 2)]
        colors = [damage_color(float(d), top) for d in damage]
        marker.colors = [c for c in colors for _ in range(3)]
        self.markers.publish(MarkerArray(markers=[marker]))

    def warming_up(self) -> bool:
        """Return whether the warm-up thread is still preparing a tool."""
        return self._warm is not None and self._warm.is_alive()

    def destroy_node(self):
        """
        Stop the warm-up thread, then destroy the node.

        The thread gets 2 s to finish; a tool still in preparation is abandoned (the cache
        is written atomically, so nothing half-written is left): waiting for it kept a
        shut-down node alive for tens of seconds on a busy machine.
        """
        self._stop.set()
        if self._warm is not None:
            self._warm.join(timeout=2.0)
        return super().destroy_node()


def _leave_warm_up(node, rc: int) -> None:
    """Exit at once if a warm-up is still running (after the node is shut down)."""
    if node.warming_up():
        # The warm-up is inside a tool's preparation (meshing, influence factors), which
        # cannot be interrupted; its cache files are written atomically, so the process
        # leaves it behind instead of waiting for it (tens of seconds on a busy machine).
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(rc)


def main(args=None) -> int:
    """Run fea_node until shut down; a bad parameter: one line, exit 2."""
    return base_node.main(FeaNode, args, on_exit=_leave_warm_up)


if __name__ == '__main__':
    sys.exit(main())
