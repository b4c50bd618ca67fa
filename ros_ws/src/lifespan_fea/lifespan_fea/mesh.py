"""
Quadratic-triangle (T6) meshes of a tool, conforming to its regions, cutouts and mount.

The linear triangulation comes from Shewchuk's Triangle (constrained, quality Delaunay)
with every region, cutout and mount edge as a segment, so each element lies in one set of
regions (its thickness is the thickest of them) and the clamp boundary is an element edge.
Mid-side nodes are added here, which fixes their order: ``elements[:, 3:]`` are the
mid-points of edges (0, 1), (1, 2) and (2, 0).
"""

from dataclasses import dataclass
import math

from lifespan_tools.tool import Tool
import numpy as np
from scipy.spatial import cKDTree
import shapely
from shapely.geometry import MultiLineString, Polygon
from shapely.ops import unary_union
import triangle


@dataclass(frozen=True)
class MeshConfig:
    """
    Meshing parameters.

    :param max_edge_m: target edge length of the triangles (m); the area bound given to
        Triangle is that of an equilateral triangle with this edge.
    :param min_angle_deg: minimum angle of any triangle (Triangle's quality bound).
    :param corner_edge_m: edge length at corners of the outline (fillet facets, re-entrant
        corners, notch tips), where stress concentrates and varies fastest.
    :param growth: how fast the edge length grows with distance from a corner (m per m),
        up to ``max_edge_m``.
    """

    max_edge_m: float = 0.0035
    min_angle_deg: float = 30.0
    corner_edge_m: float = 0.0007
    growth: float = 0.35

    def __post_init__(self):
        if not (isinstance(self.max_edge_m, (int, float)) and 1e-5 <= self.max_edge_m <= 1.0):
            raise ValueError('max_edge_m must lie in [1e-5, 1] m, got %r' % self.max_edge_m)
        if not (isinstance(self.min_angle_deg, (int, float))
                and 0.0 <= self.min_angle_deg <= 33.0):
            raise ValueError('min_angle_deg must lie in [0, 33], got %r' % self.min_angle_deg)
        if not (isinstance(self.corner_edge_m, (int, float))
                and 1e-6 <= self.corner_edge_m <= self.max_edge_m):
            raise ValueError('corner_edge_m must lie in [1e-6, max_edge_m], got %r'
                             % self.corner_edge_m)
        if not (isinstance(self.growth, (int, float)) and 0.05 <= self.growth <= 10.0):
            raise ValueError('growth must lie in [0.05, 10], got %r' % self.growth)

    @classmethod
    def of_size(cls, max_edge_m: float) -> 'MeshConfig':
        """Parameters for a target edge length, the corner size scaled with it."""
        ref = cls()
        return cls(max_edge_m=float(max_edge_m),
                   corner_edge_m=float(max_edge_m) * ref.corner_edge_m / ref.max_edge_m)

    def key(self) -> str:
        """Text that identifies these parameters in cache keys."""
        return 'T6:h=%.9g:q=%.6g:hc=%.9g:g=%.6g' % (self.max_edge_m, self.min_angle_deg,
                                                    self.corner_edge_m, self.growth)

    def edge_at(self, distance_m: np.ndarray) -> np.ndarray:
        """Target edge length at a distance from the nearest outline corner, m."""
        return np.minimum(self.max_edge_m, self.corner_edge_m + self.growth * distance_m)


@dataclass(frozen=True)
class Mesh:
    """
    A T6 mesh in the tool frame.

    :param nodes: (N, 2) node coordinates, m.
    :param elements: (E, 6) node indices, corners counter-clockwise, then mid-side nodes.
    :param thickness: (E,) out-of-plane thickness per element, m.
    :param clamped: (N,) True for nodes inside or on the mount polygon.
    :param boundary_edges: (B, 3) outline edges as (corner a, corner b, mid-side node).
    :param stress_at_outline: evaluate each element's stress at the mid-point of its outline
        edge where it has one (default), else at its centroid.
    """

    nodes: np.ndarray
    elements: np.ndarray
    thickness: np.ndarray
    clamped: np.ndarray
    boundary_edges: np.ndarray
    stress_at_outline: bool = True

    def _outline_edges(self):
        """Return (elements with an outline edge, the corner each such edge starts at)."""
        if not self.stress_at_outline or len(self.boundary_edges) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        on_outline = np.isin(self.elements[:, 3:], self.boundary_edges[:, 2])
        rows = np.nonzero(on_outline.any(axis=1))[0]
        return rows, np.argmax(on_outline[rows], axis=1)    # edge k: corner k to k + 1

    @property
    def stress_lam(self) -> np.ndarray:
        """Return the area coordinates (E, 3) of each element's stress point."""
        lam = np.full((self.n_elements, 3), 1.0 / 3.0)
        rows, first = self._outline_edges()
        lam[rows] = 0.0
        lam[rows, first] = 0.5
        lam[rows, (first + 1) % 3] = 0.5
        return lam

    @property
    def outline_tangent(self) -> np.ndarray:
        """Return (E, 2) unit tangents of the elements' outline edges (NaN for none)."""
        out = np.full((self.n_elements, 2), np.nan)
        rows, first = self._outline_edges()
        corners = self.elements[rows, :3]
        k = np.arange(len(rows))
        d = self.nodes[corners[k, (first + 1) % 3]] - self.nodes[corners[k, first]]
        out[rows] = d / np.linalg.norm(d, axis=1)[:, None]
        return out

    @property
    def stress_points(self) -> np.ndarray:
        """Return the (E, 2) positions of the elements' stress points."""
        return np.einsum('ek,ekj->ej', self.stress_lam, self.nodes[self.elements[:, :3]])

    @property
    def n_elements(self) -> int:
        """Return the number of elements."""
        return int(self.elements.shape[0])

    @property
    def centroids(self) -> np.ndarray:
        """Return the (E, 2) element centroids."""
        return self.nodes[self.elements[:, :3]].mean(axis=1)

    @property
    def areas(self) -> np.ndarray:
        """Return the (E,) element areas."""
        p = self.nodes[self.elements[:, :3]]
        d1, d2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        return 0.5 * (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])


def _segments(tool: Tool):
    """Noded segments of the outline and of every internal region, cutout and mount edge."""
    solid = tool.solid
    # Element edges must follow the outline, the mount and every change of thickness; the
    # edges between regions of equal thickness are not needed (and small angles between
    # them would only force tiny elements), so regions are merged per thickness first.
    by_thickness: dict = {}
    for r in tool.regions:
        by_thickness.setdefault(r.thickness_m, []).append(Polygon(r.polygon))
    rings = []
    for polys in by_thickness.values():
        merged = unary_union(polys)
        for part in getattr(merged, 'geoms', [merged]):
            rings += [part.exterior] + list(part.interiors)
    rings.append(Polygon(tool.mount).exterior)
    lines = [solid.exterior] + list(solid.interiors)
    if len(by_thickness) > 1:
        lines += [ring.intersection(solid) for ring in rings[:-1]]
    lines.append(rings[-1].intersection(solid))
    lines = [g for g in lines if not g.is_empty]
    noded = unary_union(lines)
    if noded.geom_type == 'LineString':
        noded = MultiLineString([noded])
    parts = [g for g in getattr(noded, 'geoms', [noded]) if g.geom_type == 'LineString']
    vertices = {}
    segments = set()
    for line in parts:
        coords = np.round(np.asarray(line.coords), 12)
        for a, b in zip(coords[:-1], coords[1:]):
            ia = vertices.setdefault(tuple(a), len(vertices))
            ib = vertices.setdefault(tuple(b), len(vertices))
            if ia != ib:
                segments.add((min(ia, ib), max(ia, ib)))
    return np.array(list(vertices)), np.array(sorted(segments))


def _corners(tool: Tool, min_turn_deg: float = 5.0) -> np.ndarray:
    """Vertices of the outline where it turns by more than ``min_turn_deg``."""
    out = []
    for ring in [tool.solid.exterior] + list(tool.solid.interiors):
        pts = np.asarray(ring.coords)[:-1]
        d_in = pts - np.roll(pts, 1, axis=0)
        d_out = np.roll(pts, -1, axis=0) - pts
        cross = d_in[:, 0] * d_out[:, 1] - d_in[:, 1] * d_out[:, 0]
        dot = np.einsum('ij,ij->i', d_in, d_out)
        turn = np.degrees(np.abs(np.arctan2(cross, dot)))
        out.append(pts[turn > min_turn_deg])
    return np.vstack(out) if out else np.zeros((0, 2))


def _triangulate(tool: Tool, config: MeshConfig) -> dict:
    """Return Triangle's mesh of the outline, graded towards the outline's corners."""
    vertices, segments = _segments(tool)
    pslg = {'vertices': vertices, 'segments': segments}
    holes = [shapely.Polygon(ring).representative_point().coords[0]
             for ring in tool.solid.interiors]
    if holes:
        pslg['holes'] = np.array(holes)
    max_area = math.sqrt(3.0) / 4.0 * config.max_edge_m ** 2
    quality = 'q%.6f' % config.min_angle_deg
    result = triangle.triangulate(pslg, 'p%sa%.15fQ' % (quality, max_area))
    # Grade the mesh towards the outline's corners: refine every triangle larger than the
    # size field allows, a few passes (Triangle's -r with per-triangle area bounds).
    corners = _corners(tool)
    if len(corners):
        tree = cKDTree(corners)
        for _ in range(8):
            cent = result['vertices'][result['triangles']].mean(axis=1)
            target = math.sqrt(3.0) / 4.0 * config.edge_at(tree.query(cent)[0]) ** 2
            p = result['vertices'][result['triangles']]
            area = 0.5 * np.abs((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
                                - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
            if np.all(area <= target * 1.01):
                break
            result = dict(result, triangle_max_area=np.maximum(target, 1e-16)[:, None])
            result = triangle.triangulate(result, 'rp%saQ' % quality)
    return result


def _solid_triangles(tool: Tool, result: dict):
    """Return ``(corner_xy, tris)``: the triangles inside the solid, counter-clockwise."""
    corner_xy = np.asarray(result['vertices'], dtype=float)
    tris = np.asarray(result['triangles'], dtype=np.int64)
    # Keep triangles inside the solid (Triangle removes concavities from the hull already;
    # this guards cutouts that touch the outline).
    cent = corner_xy[tris].mean(axis=1)
    inside = shapely.contains_xy(tool.solid, cent[:, 0], cent[:, 1])
    tris = tris[inside]
    # Counter-clockwise corners.
    p = corner_xy[tris]
    signed = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
              - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    tris[signed < 0] = tris[signed < 0][:, [0, 2, 1]]
    used = np.unique(tris)
    remap = -np.ones(len(corner_xy), dtype=np.int64)
    remap[used] = np.arange(len(used))
    return corner_xy[used], remap[tris]


def _mid_side_nodes(corner_xy: np.ndarray, tris: np.ndarray):
    """Return ``(nodes, elements (T6), boundary edges (a, b, mid))``: one mid node per edge."""
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    n_corner = len(corner_xy)
    nodes = np.vstack([corner_xy, corner_xy[uniq].mean(axis=1)])
    mids = n_corner + inverse.reshape(3, len(tris)).T
    boundary = counts == 1
    b_edges = np.column_stack([uniq[boundary], n_corner + np.nonzero(boundary)[0]])
    return nodes, np.hstack([tris, mids]), b_edges


def _thickness(tool: Tool, corner_xy: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """Return each triangle's thickness: the thickest region its centroid lies in."""
    thickness = np.zeros(len(tris))
    cent = corner_xy[tris].mean(axis=1)
    for region in tool.regions:
        within = shapely.contains_xy(Polygon(region.polygon).buffer(1e-12), cent[:, 0], cent[:, 1])
        thickness = np.where(within, np.maximum(thickness, region.thickness_m), thickness)
    if np.any(thickness <= 0):
        raise ValueError('%s: %d elements lie in no region'
                         % (tool.source, int(np.sum(thickness <= 0))))
    return thickness


def mesh_tool(tool: Tool, config: MeshConfig = MeshConfig()) -> Mesh:
    """Mesh the tool with T6 elements (see the module docstring)."""
    corner_xy, tris = _solid_triangles(tool, _triangulate(tool, config))
    nodes, elements, b_edges = _mid_side_nodes(corner_xy, tris)
    thickness = _thickness(tool, corner_xy, tris)
    mount = Polygon(tool.mount).buffer(1e-9)
    clamped = shapely.contains_xy(mount, nodes[:, 0], nodes[:, 1])
    if not clamped.any():
        raise ValueError('%s: no node lies in the mount: nothing is clamped' % tool.source)
    # Elements wholly inside the mount have zero displacement and stress and add nothing to
    # the free dofs' stiffness: drop them (the clamp boundary is an element edge, so every
    # other element keeps its free nodes). Outline nodes there stay, so loads on the clamped
    # part of the outline are accepted and do nothing.
    keep = ~np.all(clamped[elements], axis=1)
    elements, thickness = elements[keep], thickness[keep]
    used = np.unique(np.concatenate([elements.ravel(), b_edges.ravel()]))
    renum = -np.ones(len(nodes), dtype=np.int64)
    renum[used] = np.arange(len(used))
    return Mesh(nodes[used], renum[elements], thickness, clamped[used], renum[b_edges])
