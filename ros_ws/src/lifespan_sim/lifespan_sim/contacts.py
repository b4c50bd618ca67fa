"""
Contact loads on the tool, in the tool frame, in the form of DESIGN.md's ``LoadSample``.

For each pybullet contact between a tool link (body A) and anything else (body B), the
force applied to the tool is the normal force along ``contactNormalOnB`` (which points from
B towards A) plus the two lateral friction forces along their directions; the point is
``positionOnA``. Both are turned from world into the tool frame.
"""

from dataclasses import dataclass
from typing import Iterable, List, Sequence, Tuple

import numpy as np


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
