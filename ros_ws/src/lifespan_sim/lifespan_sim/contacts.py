"""
Contact loads on the tool, in the tool frame, in the form of DESIGN.md's ``LoadSample``.

For each pybullet contact between a tool link (body A) and anything else (body B), the
force applied to the tool is the normal force along ``contactNormalOnB`` (which points from
B towards A) plus the two lateral friction forces along their directions; the point is
``positionOnA``. Both are turned from world into the tool frame.

Bullet reports ``positionOnA`` of a penetrating contact up to the penetration depth inside
the other body, i.e. just off the tool's outline. :func:`snap_to_outline` moves such points
(within ``SNAP_M``) onto the outline, the nearest point of the tool, so the FEA receives
them; points farther off are left as they are and the FEA rejects them with an error.
"""

from dataclasses import dataclass
from typing import Iterable, List, Sequence, Tuple

import numpy as np
import shapely
from shapely.geometry import Point

#: Contact points up to this far outside the tool's outline are moved onto it, m.
SNAP_M = 0.005


@dataclass(frozen=True, eq=False)
class ContactSample:
    """Every contact on the tool at one physics substep (tool frame, SI)."""

    time: float
    points: np.ndarray      # (k, 3) m
    forces: np.ndarray      # (k, 3) N, applied to the tool

    def as_dict(self) -> dict:
        """Plain form for ``info`` dicts: {'time', 'points', 'forces'}."""
        return {'time': self.time, 'points': self.points, 'forces': self.forces}


def world_to_frame(position: Sequence[float], rotation: np.ndarray,
                   points: np.ndarray, vectors: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Express world points and free vectors in a frame given by its world pose."""
    r = np.asarray(rotation, dtype=float).reshape(3, 3)
    p = (np.asarray(points, dtype=float) - np.asarray(position, dtype=float)) @ r
    v = np.asarray(vectors, dtype=float) @ r
    return p, v


def tool_contacts(contact_points: Iterable[tuple], tool_links: Sequence[int],
                  tool_position: Sequence[float], tool_rotation: np.ndarray,
                  time: float) -> ContactSample:
    """
    Build one :class:`ContactSample` from ``getContactPoints(bodyA=robot)`` results.

    Contacts of non-tool links are skipped; contacts with zero force are kept out.
    """
    links = set(tool_links)
    pts: List[Sequence[float]] = []
    forces: List[np.ndarray] = []
    for c in contact_points:
        if c[3] not in links:
            continue
        normal = np.asarray(c[7]) * c[9]
        friction = np.asarray(c[11]) * c[10] + np.asarray(c[13]) * c[12]
        force = normal + friction
        if not np.any(force):
            continue
        pts.append(c[5])
        forces.append(force)
    if not pts:
        return ContactSample(time, np.zeros((0, 3)), np.zeros((0, 3)))
    p, f = world_to_frame(tool_position, tool_rotation, np.asarray(pts), np.asarray(forces))
    return ContactSample(time, p, f)


def snap_to_outline(points: np.ndarray, solid, max_m: float = SNAP_M) -> np.ndarray:
    """
    Move tool-frame points lying outside ``solid`` by at most ``max_m`` onto its outline.

    ``solid`` is the tool's shapely polygon (x-y). The z coordinates are kept.
    """
    pts = np.array(points, dtype=float, copy=True)
    if len(pts) == 0:
        return pts
    inside = shapely.contains_xy(solid, pts[:, 0], pts[:, 1])
    for i in np.flatnonzero(~inside):
        p = Point(pts[i, 0], pts[i, 1])
        if solid.distance(p) <= max_m:
            q = solid.boundary.interpolate(solid.boundary.project(p))
            pts[i, 0], pts[i, 1] = q.x, q.y
    return pts
