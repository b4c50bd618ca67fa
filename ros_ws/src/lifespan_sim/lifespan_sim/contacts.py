"""
Contact loads on the tool, in the tool frame, as a :class:`~lifespan_tools.history.LoadHistory`.

For each pybullet contact between a tool link (body A) and anything else (body B), the
force applied to the tool is the normal force along ``contactNormalOnB`` (which points from
B towards A) plus the two lateral friction forces along their directions; the point is
``positionOnA``. Both are turned from world into the tool frame (:class:`ContactRecorder`).

A task where what happens along the plate normal is the solver's choice, not physics,
records its contacts without it (``out_of_plane_as_solved=False``: Object-Moving, which
pushes with the plate's edge). Two things are then left out: the friction's component along
the tool frame's z (the object's vertical chatter in the solver drives Coulomb friction
along it; see ``scripts/studies/sim/vertical_friction.py``), and the contact's height across the
plate's thickness (an edge pressed over its thickness has its resultant on the mid-plane;
where the solver puts its contact points across it does not converge with the physics
rate: ``docs/fea/convergence_plate.md``), so the points go to z = 0. The normal force is
kept whole, and the in-plane forces and points are unchanged.

Bullet reports ``positionOnA`` of a penetrating contact up to the penetration depth inside
the other body, i.e. just off the tool's outline. :func:`snap_to_outline` moves such points
(within ``SNAP_M``) onto the outline, the nearest point of the tool, so the FEA receives
them; points farther off are left as they are and the FEA rejects them with an error.
"""

from typing import Iterable, Sequence

from lifespan_tools.history import LoadHistory
import numpy as np
import shapely

#: Contact points up to this far outside the tool's outline are moved onto it, m.
SNAP_M = 0.005


def _force_rows(contact_points: Iterable[tuple], links: set) -> list:
    """
    Rows of the tool links' contacts, world: point on A (3), normal force (3), friction (3).

    The force on the tool is the sum of the last two.
    """
    rows = []
    for c in contact_points:
        if c[3] in links:
            n, f1, f2 = c[7], c[11], c[13]
            fn, t1, t2 = c[9], c[10], c[12]
            normal = (n[0] * fn, n[1] * fn, n[2] * fn)
            friction = (f1[0] * t1 + f2[0] * t2, f1[1] * t1 + f2[1] * t2,
                        f1[2] * t1 + f2[2] * t2)
            if normal != (0.0, 0.0, 0.0) or friction != (0.0, 0.0, 0.0):
                rows.append((*c[5], *normal, *friction))
    return rows


class ContactRecorder:
    """
    Collects the tool's contacts substep by substep; converts them in one batch.

    Per substep only the raw pybullet rows (and, when there are any, the tool pose) are
    kept; the change to the tool frame and the snapping onto the outline run once per
    control period (they cost more than the physics step when done per substep).

    :param tool_links: pybullet link indices of the tool.
    :param solid: the tool's shapely polygon, for :func:`snap_to_outline` (or None).
    :param out_of_plane_as_solved: keep the friction along the plate normal and the
        contacts' height across the thickness as the solver gives them (see the module
        docstring).
    """

    def __init__(self, tool_links: Sequence[int], solid=None, out_of_plane_as_solved=True):
        self.links = set(tool_links)
        self.solid = solid
        self.out_of_plane_as_solved = bool(out_of_plane_as_solved)
        self._times, self._poses, self._rows = [], [], []

    def add(self, time: float, tool_pose, contact_points: Iterable[tuple]) -> None:
        """
        Record one substep's ``getContactPoints(bodyA=robot)`` results.

        :param tool_pose: ``(position (3,), rotation (3, 3))`` of the tool frame in the
            world, or a function returning it, called only when the tool has a contact.
        """
        rows = _force_rows(contact_points, self.links)
        self._times.append(time)
        self._rows.append(rows)
        if rows:
            self._poses.append(tool_pose() if callable(tool_pose) else tool_pose)

    def history(self) -> LoadHistory:
        """Return the recorded substeps (one sample each, tool frame), then clear them."""
        counts = [len(r) for r in self._rows]
        points = forces = np.zeros((0, 3))
        if sum(counts):
            rows = np.array([row for r in self._rows for row in r], dtype=float)
            which = np.repeat(np.arange(len(self._poses)), [c for c in counts if c])
            pos = np.array([p for p, _ in self._poses], dtype=float)[which]
            rot = np.array([r for _, r in self._poses], dtype=float)[which]
            # Row vector times R: world -> tool frame for each contact.
            points = np.einsum('ki,kij->kj', rows[:, :3] - pos, rot)
            friction = np.einsum('ki,kij->kj', rows[:, 6:9], rot)
            if not self.out_of_plane_as_solved:
                friction[:, 2] = 0.0
                points[:, 2] = 0.0
            forces = np.einsum('ki,kij->kj', rows[:, 3:6], rot) + friction
            if self.solid is not None:
                points = snap_to_outline(points, self.solid)
        out = LoadHistory.from_arrays(self._times, np.repeat(np.arange(len(counts)), counts),
                                      points, forces, min_samples=0)
        self._times, self._poses, self._rows = [], [], []
        return out


def snap_to_outline(points: np.ndarray, solid, max_m: float = SNAP_M) -> np.ndarray:
    """
    Move tool-frame points lying outside ``solid`` by at most ``max_m`` onto its outline.

    ``solid`` is the tool's shapely polygon (x-y). The z coordinates are kept.
    """
    pts = np.array(points, dtype=float, copy=True)
    if len(pts) == 0:
        return pts
    outside = ~shapely.contains_xy(solid, pts[:, 0], pts[:, 1])
    if not outside.any():
        return pts
    idx = np.flatnonzero(outside)
    geoms = shapely.points(pts[idx, :2])
    near = shapely.distance(solid, geoms) <= max_m
    if near.any():
        boundary = solid.boundary
        on = shapely.line_interpolate_point(
            boundary, shapely.line_locate_point(boundary, geoms[near]))
        pts[idx[near], :2] = shapely.get_coordinates(on)
    return pts
