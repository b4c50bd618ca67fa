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

from lifespan_fea.tool import Tool
import numpy as np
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
    """

    max_edge_m: float = 0.003
    min_angle_deg: float = 30.0

    def __post_init__(self):
        if not (isinstance(self.max_edge_m, (int, float)) and 1e-5 <= self.max_edge_m <= 1.0):
            raise ValueError('max_edge_m must lie in [1e-5, 1] m, got %r' % self.max_edge_m)
        if not (isinstance(self.min_angle_deg, (int, float))
                and 0.0 <= self.min_angle_deg <= 33.0):
            raise ValueError('min_angle_deg must lie in [0, 33], got %r' % self.min_angle_deg)

    def key(self) -> str:
        """Text that identifies these parameters in cache keys."""
        return 'T6:h=%.9g:q=%.6g' % (self.max_edge_m, self.min_angle_deg)


@dataclass(frozen=True)
class Mesh:
    """
    A T6 mesh in the tool frame.

    :param nodes: (N, 2) node coordinates, m.
    :param elements: (E, 6) node indices, corners counter-clockwise, then mid-side nodes.
    :param thickness: (E,) out-of-plane thickness per element, m.
    :param clamped: (N,) True for nodes inside or on the mount polygon.
    :param boundary_edges: (B, 3) outline edges as (corner a, corner b, mid-side node).
    """

    nodes: np.ndarray
    elements: np.ndarray
    thickness: np.ndarray
    clamped: np.ndarray
    boundary_edges: np.ndarray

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
    rings = [Polygon(r.polygon).exterior for r in tool.regions]
    rings += [Polygon(c).exterior for c in tool.cutouts]
    rings.append(Polygon(tool.mount).exterior)
    lines = [solid.exterior] + list(solid.interiors)
    for ring in rings:
        inside = ring.intersection(solid)
        if not inside.is_empty:
            lines.append(inside)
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


def mesh_tool(tool: Tool, config: MeshConfig = MeshConfig()) -> Mesh:
    """Mesh the tool with T6 elements (see the module docstring)."""
    vertices, segments = _segments(tool)
    pslg = {'vertices': vertices, 'segments': segments}
    holes = [shapely.Polygon(ring).representative_point().coords[0]
             for ring in tool.solid.interiors]
    if holes:
        pslg['holes'] = np.array(holes)
    max_area = math.sqrt(3.0) / 4.0 * config.max_edge_m ** 2
    result = triangle.triangulate(pslg, 'pq%.6fa%.15fQ' % (config.min_angle_deg, max_area))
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
    tris = remap[tris]
    corner_xy = corner_xy[used]

    # Mid-side nodes, one per unique edge.
    edges = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    key = np.sort(edges, axis=1)
    uniq, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    n_corner = len(corner_xy)
    mid_xy = corner_xy[uniq].mean(axis=1)
    nodes = np.vstack([corner_xy, mid_xy])
    n_tri = len(tris)
    mids = n_corner + inverse.reshape(3, n_tri).T
    elements = np.hstack([tris, mids])

    boundary = counts == 1
    b_edges = np.column_stack([uniq[boundary], n_corner + np.nonzero(boundary)[0]])

    thickness = np.zeros(n_tri)
    cent = corner_xy[tris].mean(axis=1)
    for region in tool.regions:
        within = shapely.contains_xy(Polygon(region.polygon).buffer(1e-12), cent[:, 0], cent[:, 1])
        thickness = np.where(within, np.maximum(thickness, region.thickness_m), thickness)
    if np.any(thickness <= 0):
        raise ValueError('%s: %d elements lie in no region'
                         % (tool.source, int(np.sum(thickness <= 0))))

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
