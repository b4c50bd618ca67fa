"""
Reference load histories: a front push and a side push on a tool's head.

They stand in for an Object-Moving episode until the simulator provides real ones: the
object is pushed with the tool's front face (the top of the head, pushing along -y) or
with its side face (pushing along -x or +x), the contact sliding a little along the face
while the force ramps up, pulsates with stick-slip and ramps down.
"""

import math
from typing import Tuple

from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import Tool
import numpy as np
from shapely.geometry import LineString


def face_point(tool: Tool, side: str) -> Tuple[np.ndarray, np.ndarray]:
    """
    Outline point of the head's front ('front') or side ('side') face and inward normal.

    Front: where the vertical line through the head's centre leaves the top of the tool.
    Side: where the horizontal line through the head's middle leaves the tool on the side
    farther from the mount axis.
    """
    minx, miny, maxx, maxy = tool.solid.bounds
    head_y = 0.5 * (0.06 + maxy)
    if side == 'front':
        x_c = 0.5 * (minx + maxx)
        line = LineString([(x_c, maxy + 0.05), (x_c, miny - 0.05)])
        hit = line.intersection(tool.solid.exterior)
        pts = np.array([g.coords[0] for g in getattr(hit, 'geoms', [hit])])
        p = pts[np.argmax(pts[:, 1])]
        return p, np.array([0.0, -1.0])
    if side != 'side':
        raise ValueError("side must be 'front' or 'side'")
    line = LineString([(minx - 0.05, head_y), (maxx + 0.05, head_y)])
    hit = line.intersection(tool.solid.exterior)
    pts = np.array([g.coords[0] for g in getattr(hit, 'geoms', [hit])])
    right, left = pts[np.argmax(pts[:, 0])], pts[np.argmin(pts[:, 0])]
    if abs(right[0]) >= abs(left[0]):
        return right, np.array([-1.0, 0.0])
    return left, np.array([1.0, 0.0])


def push_history(tool: Tool, side: str, peak_force_n: float = 15.0, n_samples: int = 480,
                 duration_s: float = 4.8, slide_m: float = 0.01,
                 friction: float = 0.3) -> LoadHistory:
    """Build a push on one face (see the module docstring) as a :class:`LoadHistory`."""
    p0, inward = face_point(tool, side)
    tangent = np.array([-inward[1], inward[0]])
    t = np.linspace(0.0, duration_s, n_samples)
    phase = t / duration_s
    envelope = np.sin(math.pi * phase) ** 2
    pulse = 1.0 + 0.25 * np.sin(2 * math.pi * 6 * phase)
    normal_n = peak_force_n * envelope * pulse
    offset = slide_m * (phase - 0.5)
    points = p0[None, :] + offset[:, None] * tangent[None, :]
    # Force on the tool: the object pushes back along the inward normal, friction along
    # the face against the sliding.
    forces = normal_n[:, None] * inward[None, :] - friction * normal_n[:, None] * tangent
    return LoadHistory.from_arrays(
        t, np.arange(n_samples), np.column_stack([points, np.zeros(n_samples)]),
        np.column_stack([forces, np.zeros(n_samples)]))
