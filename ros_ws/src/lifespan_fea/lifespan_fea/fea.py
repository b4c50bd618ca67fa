"""
Linear-elastic plane-stress FEA on T6 meshes: stiffness, point loads, solve, stresses.

Quadratic triangles with straight sides have a constant Jacobian; the stiffness is
integrated exactly by the 3-point rule (its integrand is quadratic). Each element's stress
is evaluated at one point: the mid-point of its edge on the tool's outline, where fatigue
cracks start (the T6 stress field is linear, so this is its surface value), or its
centroid for elements inside the plate. Point loads anywhere on the tool are distributed
consistently: on the outline with the quadratic edge shape functions, inside an element
with its shape functions (work-equivalent nodal forces, f_i = N_i(p) F).
"""

from dataclasses import dataclass
from typing import NamedTuple, Sequence, Tuple

from lifespan_fea.mesh import Mesh
from lifespan_tools.tool import Material
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree
import shapely
from shapely.geometry import Polygon

# 3-point rule on the reference triangle (area coordinates, weight 1/3 each).
GAUSS_L = np.array([[2 / 3, 1 / 6, 1 / 6], [1 / 6, 2 / 3, 1 / 6], [1 / 6, 1 / 6, 2 / 3]])


class FeaError(ValueError):
    """An FEA problem that cannot be solved as posed (a clear error, never a silent solve)."""


def plane_stress_d(material: Material) -> np.ndarray:
    """Plane-stress elasticity matrix D (3x3), Voigt order (xx, yy, xy engineering)."""
    e, nu = material.youngs_modulus_pa, material.poissons_ratio
    return e / (1 - nu ** 2) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])


def shape_t6(lam: np.ndarray) -> np.ndarray:
    """T6 shape functions at area coordinates ``lam`` (..., 3) -> (..., 6)."""
    l1, l2, l3 = lam[..., 0], lam[..., 1], lam[..., 2]
    return np.stack([l1 * (2 * l1 - 1), l2 * (2 * l2 - 1), l3 * (2 * l3 - 1),
                     4 * l1 * l2, 4 * l2 * l3, 4 * l3 * l1], axis=-1)


def _geometry(mesh: Mesh):
    """Per element: twice the area and the area-coordinate gradients dL/dx, dL/dy."""
    p = mesh.nodes[mesh.elements[:, :3]]
    x, y = p[..., 0], p[..., 1]
    b = np.stack([y[:, 1] - y[:, 2], y[:, 2] - y[:, 0], y[:, 0] - y[:, 1]], axis=1)
    c = np.stack([x[:, 2] - x[:, 1], x[:, 0] - x[:, 2], x[:, 1] - x[:, 0]], axis=1)
    two_a = x[:, 1] * y[:, 2] - x[:, 2] * y[:, 1] - x[:, 0] * y[:, 2] + x[:, 2] * y[:, 0] \
        + x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0]
    if np.any(two_a <= 0):
        raise FeaError('mesh has %d elements of zero or negative area'
                       % int(np.sum(two_a <= 0)))
    return two_a, b / two_a[:, None], c / two_a[:, None]


def strain_matrices(mesh: Mesh, lam: np.ndarray) -> np.ndarray:
    """
    B matrices (E, Q, 3, 12) at area coordinates ``lam``; dofs (u0, v0, u1, v1, ...).

    ``lam`` is (Q, 3), the same points in every element, or (E, Q, 3), per element.
    """
    _, dlx, dly = _geometry(mesh)
    lam = np.broadcast_to(lam, (mesh.n_elements,) + np.shape(lam)[-2:])
    l1, l2, l3 = lam[..., 0], lam[..., 1], lam[..., 2]
    # dN/dL (E, Q, 6, 3)
    dndl = np.zeros(lam.shape[:2] + (6, 3))
    dndl[..., 0, 0] = 4 * l1 - 1
    dndl[..., 1, 1] = 4 * l2 - 1
    dndl[..., 2, 2] = 4 * l3 - 1
    dndl[..., 3, 0], dndl[..., 3, 1] = 4 * l2, 4 * l1
    dndl[..., 4, 1], dndl[..., 4, 2] = 4 * l3, 4 * l2
    dndl[..., 5, 2], dndl[..., 5, 0] = 4 * l1, 4 * l3
    dnx = np.einsum('eqnk,ek->eqn', dndl, dlx)
    dny = np.einsum('eqnk,ek->eqn', dndl, dly)
    bmat = np.zeros(lam.shape[:2] + (3, 12))
    bmat[:, :, 0, 0::2] = dnx
    bmat[:, :, 1, 1::2] = dny
    bmat[:, :, 2, 0::2] = dny
    bmat[:, :, 2, 1::2] = dnx
    return bmat


def element_dofs(mesh: Mesh) -> np.ndarray:
    """(E, 12) global dof numbers of each element (2 per node, x then y)."""
    return np.stack([2 * mesh.elements, 2 * mesh.elements + 1], axis=-1).reshape(-1, 12)


def assemble_stiffness(mesh: Mesh, material: Material) -> sp.csr_matrix:
    """Global stiffness K (2N x 2N), K = sum_e t_e A_e sum_q w_q B^T D B."""
    two_a, _, _ = _geometry(mesh)
    d = plane_stress_d(material)
    bmat = strain_matrices(mesh, GAUSS_L)
    weight = (mesh.thickness * two_a / 2.0 / 3.0)[:, None]
    ke = np.einsum('eqip,ij,eqjr->epr', bmat, d, bmat) * weight[:, :, None]
    dofs = element_dofs(mesh)
    rows = np.repeat(dofs, 12, axis=1).ravel()
    cols = np.tile(dofs, (1, 12)).ravel()
    n = 2 * len(mesh.nodes)
    return sp.coo_matrix((ke.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def stress_operator(mesh: Mesh, material: Material) -> sp.csr_matrix:
    """
    Sparse S (3E x 2N): stresses at each element's stress point, rows (sxx | syy | sxy) = S u.

    The stress point is :attr:`Mesh.stress_lam`: the mid-point of an element's outline edge
    (the T6 stress field is linear, so this is its surface value) or its centroid.
    """
    d = plane_stress_d(material)
    db = np.einsum('ij,ejp->eip', d, strain_matrices(mesh, mesh.stress_lam[:, None, :])[:, 0])
    n_e = mesh.n_elements
    dofs = element_dofs(mesh)
    rows = (np.arange(3)[None, :, None] * n_e + np.arange(n_e)[:, None, None])
    rows = np.broadcast_to(rows, (n_e, 3, 12)).ravel()
    cols = np.broadcast_to(dofs[:, None, :], (n_e, 3, 12)).ravel()
    return sp.coo_matrix((db.ravel(), (rows, cols)), shape=(3 * n_e, 2 * len(mesh.nodes))).tocsr()


def von_mises(sxx: np.ndarray, syy: np.ndarray, sxy: np.ndarray) -> np.ndarray:
    """Plane-stress von Mises stress sqrt(sxx^2 - sxx syy + syy^2 + 3 sxy^2)."""
    return np.sqrt(np.maximum(sxx * sxx - sxx * syy + syy * syy + 3.0 * sxy * sxy, 0.0))


@dataclass(frozen=True)
class LoadMapperConfig:
    """
    How contact points are placed on the mesh.

    :param tolerance_m: points up to this far outside the tool, or this close to its
        outline, are put on the nearest outline edge; points farther outside are rejected.
    """

    tolerance_m: float = 0.002

    def __post_init__(self):
        if not (isinstance(self.tolerance_m, (int, float)) and 0 <= self.tolerance_m <= 0.05):
            raise ValueError('tolerance_m must lie in [0, 0.05] m, got %r' % self.tolerance_m)


class Placement(NamedTuple):
    """Where point loads act: nodes and weights (L, 6); outline edge (-1: inside) and s."""

    nodes: np.ndarray
    weights: np.ndarray
    edge: np.ndarray
    s: np.ndarray


def edge_shape(s: np.ndarray) -> np.ndarray:
    """Quadratic edge shape functions (..., 3) at s in [0, 1]: corner a, corner b, mid."""
    s = np.asarray(s, dtype=float)
    return np.stack([(1 - s) * (1 - 2 * s), s * (2 * s - 1), 4 * s * (1 - s)], axis=-1)


class LoadMapper:
    """Turns point loads (tool frame) into consistent nodal forces on a mesh."""

    def __init__(self, mesh: Mesh, mount: Sequence[Tuple[float, float]],
                 config: LoadMapperConfig = LoadMapperConfig()):
        self.mesh = mesh
        self._mount = Polygon(mount).buffer(1e-9)
        self.config = config
        be = mesh.boundary_edges
        self._a = mesh.nodes[be[:, 0]]
        self._ab = mesh.nodes[be[:, 1]] - self._a
        self._len2 = np.einsum('ij,ij->i', self._ab, self._ab)
        mid = self._a + 0.5 * self._ab
        self._edge_tree = cKDTree(mid)
        self._elem_tree = cKDTree(mesh.centroids)
        _, self._dlx, self._dly = _geometry(mesh)
        self._corners = mesh.nodes[mesh.elements[:, :3]]

    def nodal_weights(self, points: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """
        Map points (L, 2) to (nodes (L, 6), weights (L, 6)).

        A load F at point l becomes forces ``weights[l, k] * F`` on nodes ``nodes[l, k]``
        (unused slots have weight 0). Raises ``ValueError`` for points off the tool.
        """
        placed = self.place(points)
        return placed.nodes, placed.weights

    def place(self, points: np.ndarray) -> Placement:
        """Like :meth:`nodal_weights`, also giving the outline edge and its parameter."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2)
        n_pts = len(pts)
        nodes = np.zeros((n_pts, 6), dtype=np.int64)
        weights = np.zeros((n_pts, 6))
        edge = -np.ones(n_pts, dtype=np.int64)
        param = np.zeros(n_pts)
        if n_pts == 0:
            return Placement(nodes, weights, edge, param)
        k = min(8, len(self._len2))
        _, cand = self._edge_tree.query(pts, k=k)
        cand = cand.reshape(n_pts, k)
        ap = pts[:, None, :] - self._a[cand]
        s = np.clip(np.einsum('lkj,lkj->lk', ap, self._ab[cand]) / self._len2[cand], 0.0, 1.0)
        foot = self._a[cand] + s[..., None] * self._ab[cand]
        dist = np.linalg.norm(pts[:, None, :] - foot, axis=-1)
        best = np.argmin(dist, axis=1)
        rows = np.arange(n_pts)
        d_edge = dist[rows, best]
        on_edge = d_edge <= self.config.tolerance_m
        if np.any(on_edge):
            e = cand[rows, best][on_edge]
            t = s[rows, best][on_edge]
            be = self.mesh.boundary_edges[e]
            nodes[on_edge, :3] = be
            weights[on_edge, :3] = edge_shape(t)
            edge[on_edge] = e
            param[on_edge] = t
        inner = ~on_edge
        if np.any(inner):
            idx = np.nonzero(inner)[0]
            elem, lam = self._locate(pts[idx])
            # Inside the mount (clamped, no elements kept there): the load does nothing.
            in_mount = shapely.contains_xy(self._mount, pts[idx, 0], pts[idx, 1])
            lost = (elem < 0) & ~in_mount
            if np.any(lost):
                bad = pts[idx[lost][0]]
                raise ValueError('%d contact point(s) off the tool, e.g. (%.6g, %.6g) m is '
                                 '%.3g mm from it (tolerance %.3g mm)'
                                 % (int(lost.sum()), bad[0], bad[1],
                                    1e3 * float(d_edge[idx[lost][0]]),
                                    1e3 * self.config.tolerance_m))
            found = elem >= 0
            nodes[idx[found]] = self.mesh.elements[elem[found]]
            weights[idx[found]] = shape_t6(lam[found])
        return Placement(nodes, weights, edge, param)

    def _locate(self, pts: np.ndarray):
        """Element containing each point and its area coordinates (-1 where none)."""
        k = min(12, self.mesh.n_elements)
        _, cand = self._elem_tree.query(pts, k=k)
        cand = cand.reshape(len(pts), k)
        p0 = self._corners[cand]
        rel = pts[:, None, :] - p0[:, :, 0, :]
        # Area coordinates from the gradients: L_i = L_i(p0) + grad L_i . (p - p0)
        lam = np.einsum('lkj,lkij->lki', rel, np.stack([self._dlx[cand], self._dly[cand]], -1))
        lam[..., 0] += 1.0
        ok = np.all(lam >= -1e-9, axis=-1)
        has = ok.any(axis=1)
        first = np.argmax(ok, axis=1)
        rows = np.arange(len(pts))
        elem = np.where(has, cand[rows, first], -1)
        return elem, np.clip(lam[rows, first], 0.0, 1.0)


class PlaneStressModel:
    """
    Stiffness of one tool mesh, factorised once over the free dofs.

    Raises :class:`FeaError` for a mesh with no clamped node or a singular system.
    """

    def __init__(self, mesh: Mesh, material: Material):
        self.mesh = mesh
        self.material = material
        if not mesh.clamped.any():
            raise FeaError('no clamped material: the stiffness matrix would be singular')
        if np.sum(mesh.areas) <= 0:
            raise FeaError('the mesh has zero area')
        self.K = assemble_stiffness(mesh, material)
        self.S = stress_operator(mesh, material)
        fixed = np.repeat(mesh.clamped, 2)
        self.free = np.nonzero(~fixed)[0]
        self.n_dof = 2 * len(mesh.nodes)
        self._kff = self.K[self.free][:, self.free].tocsc()
        try:
            self._lu = spla.splu(self._kff)
        except RuntimeError as exc:
            raise FeaError('singular stiffness matrix: %s' % exc) from exc

    def solve(self, f: np.ndarray, check: bool = True) -> np.ndarray:
        """Displacements u (2N,) or (2N, k) for nodal forces f; clamped dofs are zero."""
        f = np.asarray(f, dtype=float)
        rhs = f[self.free]
        uf = self._lu.solve(rhs)
        if check:
            res = self._kff @ uf - rhs
            scale = max(float(np.abs(rhs).max()), 1e-300)
            if not np.all(np.isfinite(uf)) or float(np.abs(res).max()) > 1e-6 * scale:
                raise FeaError('singular or ill-conditioned stiffness: residual %.3g of %.3g'
                               % (float(np.abs(res).max()), scale))
        u = np.zeros(f.shape)
        u[self.free] = uf
        return u

    def stresses(self, u: np.ndarray) -> np.ndarray:
        """Compute the stresses at the elements' stress points, (3, E) or (3, E, k), from u."""
        s = self.S @ u
        return s.reshape((3, self.mesh.n_elements) + s.shape[1:])

    def load_vector(self, mapper: LoadMapper, points: np.ndarray,
                    forces: np.ndarray) -> np.ndarray:
        """Nodal force vector (2N,) for point loads (points (L, 2), forces (L, 2))."""
        nodes, w = mapper.nodal_weights(points)
        f = np.zeros(self.n_dof)
        forces = np.asarray(forces, dtype=float).reshape(-1, 2)
        np.add.at(f, 2 * nodes, w * forces[:, :1])
        np.add.at(f, 2 * nodes + 1, w * forces[:, 1:2])
        return f
