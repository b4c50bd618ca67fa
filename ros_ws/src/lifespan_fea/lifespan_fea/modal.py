"""
In-plane natural frequencies of a tool with its mount clamped.

The FEA is quasi-static, so it is valid only well below the tool's first natural
frequency; the load conditioning keeps the loads below a quarter of it
(:mod:`lifespan_fea.conditioning`). The consistent mass matrix is assembled on the same T6
mesh as the stiffness, M = sum_e rho t_e int N^T N dA (a 6-point rule of degree 4, exact
for the products of quadratic shape functions on straight-sided triangles), and
K phi = omega^2 M phi is solved for the lowest modes by shift-invert Lanczos
(``scipy.sparse.linalg.eigsh`` with sigma = 0) over the free dofs.
"""

import math

from lifespan_fea.fea import _geometry, assemble_stiffness, FeaError, shape_t6
from lifespan_fea.mesh import Mesh
from lifespan_tools.tool import Material
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

# Dunavant's 6-point rule (degree 4) on the reference triangle: area coordinates, weights
# (summing to 1).
_A, _B = 0.445948490915965, 0.091576213509771
QUAD_L = np.array([[1 - 2 * _A, _A, _A], [_A, 1 - 2 * _A, _A], [_A, _A, 1 - 2 * _A],
                   [1 - 2 * _B, _B, _B], [_B, 1 - 2 * _B, _B], [_B, _B, 1 - 2 * _B]])
QUAD_W = np.array([0.223381589678011] * 3 + [0.109951743655322] * 3)


def assemble_mass(mesh: Mesh, material: Material) -> sp.csr_matrix:
    """Consistent mass matrix M (2N x 2N), kg: rho t_e A_e sum_q w_q N^T N per element."""
    two_a, _, _ = _geometry(mesh)
    n = shape_t6(QUAD_L)                                        # (Q, 6)
    scalar = np.einsum('q,qi,qj->ij', QUAD_W, n, n)             # int N^T N dA / A
    m_e = (material.density_kg_m3 * mesh.thickness * two_a / 2.0)[:, None, None] * scalar
    rows, cols, vals = [], [], []
    for axis in (0, 1):
        dofs = 2 * mesh.elements + axis                         # (E, 6)
        rows.append(np.repeat(dofs, 6, axis=1).ravel())
        cols.append(np.tile(dofs, (1, 6)).ravel())
        vals.append(m_e.ravel())
    size = 2 * len(mesh.nodes)
    return sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                         shape=(size, size)).tocsr()


def natural_frequencies(mesh: Mesh, material: Material, n_modes: int = 3) -> np.ndarray:
    """Return the lowest ``n_modes`` in-plane natural frequencies (Hz), clamped mount."""
    if not mesh.clamped.any():
        raise FeaError('no clamped material: the tool would move as a rigid body')
    free = np.nonzero(~np.repeat(mesh.clamped, 2))[0]
    k = assemble_stiffness(mesh, material)[free][:, free].tocsc()
    m = assemble_mass(mesh, material)[free][:, free].tocsc()
    n_modes = int(min(n_modes, len(free) - 2))
    omega2 = spla.eigsh(k, k=n_modes, M=m, sigma=0.0, which='LM',
                        return_eigenvectors=False)
    return np.sqrt(np.sort(np.maximum(omega2, 0.0))) / (2.0 * math.pi)
