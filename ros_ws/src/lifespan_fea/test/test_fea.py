"""Plane-stress T6 FEA against beam theory, its own refinement and scikit-fem."""

from lifespan_fea.fea import FeaError, LoadMapper, PlaneStressModel
from lifespan_fea.mesh import Mesh, mesh_tool, MeshConfig
from lifespan_tools.tool import parse_tool
import numpy as np
import pytest

L, H, T, P = 0.100, 0.010, 0.005, 10.0          # free length, depth, thickness (m), load (N)
E, NU = 2.0e9, 0.35
CLAMP = 0.005                                     # clamped length beyond x = 0 (m)

CANTILEVER = """
name: cantilever
thickness: %g
material: {youngs_modulus_pa: 2.0e9, poissons_ratio: 0.35, density_kg_m3: 1000,
           basquin_a: 1e62, basquin_b: 8}
regions:
  - polygon: [[-%g, -0.005], [0.1, -0.005], [0.1, 0.005], [-%g, 0.005]]
mount:
  polygon: [[-0.01, -0.006], [0.0, -0.006], [0.0, 0.006], [-0.01, 0.006]]
""" % (T, CLAMP, CLAMP)


def _solve(h=None):
    tool = parse_tool(CANTILEVER, 'cantilever')
    mesh = mesh_tool(tool, MeshConfig() if h is None else MeshConfig.of_size(h))
    model = PlaneStressModel(mesh, tool.material)
    mapper = LoadMapper(mesh, tool.mount)
    # Tip shear as parabolic point loads over the end face (total P, downwards).
    ys = np.linspace(-H / 2, H / 2, 41)
    w = 1 - (2 * ys / H) ** 2
    w /= w.sum()
    f = model.load_vector(mapper, np.column_stack([np.full_like(ys, L), ys]),
                          np.column_stack([np.zeros_like(ys), -P * w]))
    u = model.solve(f)
    return tool, mesh, model, u


def _tip(mesh, u):
    tip = int(np.argmin(np.linalg.norm(mesh.nodes - [L, 0.0], axis=1)))
    return -u[2 * tip + 1]


def _mid_span_stress_error(mesh, model, u):
    """Largest error of sigma_xx near mid-span against M y / I (exact there in 2-D)."""
    s = model.stresses(u)
    c = mesh.stress_points
    inertia = T * H ** 3 / 12
    sel = (np.abs(c[:, 0] - L / 2) < 0.004) & (np.abs(c[:, 1]) > 0.25 * H)
    assert sel.sum() >= 4
    expected = P * (L - c[sel, 0]) * c[sel, 1] / inertia
    return np.max(np.abs(s[0, sel] - expected)) / np.max(np.abs(expected))


def test_bending_stress_at_mid_span_matches_euler_bernoulli():
    _, mesh, model, u = _solve()
    assert _mid_span_stress_error(mesh, model, u) < 0.03


def test_tip_deflection_matches_timoshenko():
    _, mesh, _, u = _solve()
    inertia, area = T * H ** 3 / 12, T * H
    shear = E / (2 * (1 + NU))
    timoshenko = P * L ** 3 / (3 * E * inertia) + P * L / (5 / 6 * shear * area)
    assert _tip(mesh, u) == pytest.approx(timoshenko, rel=0.03)


def test_converges_under_refinement():
    errors = [_mid_span_stress_error(m, model, u)
              for _, m, model, u in (_solve(h) for h in (0.004, 0.002, 0.001, 0.0005))]
    assert np.all(np.diff(errors) < 0), errors
    assert errors[-1] < errors[0] / 4
    tips = [_tip(m, u) for _, m, _, u in (_solve(h) for h in (0.004, 0.001))]
    assert abs(tips[1] - tips[0]) < 0.002 * tips[1]


def test_matches_scikit_fem():
    """Same mesh, same P2 elements and nodal loads, assembled and solved by scikit-fem."""
    skfem = pytest.importorskip('skfem')
    from skfem.models.elasticity import linear_elasticity

    tool, mesh, model, u = _solve(0.002)
    corners = np.unique(mesh.elements[:, :3])
    renum = -np.ones(len(mesh.nodes), dtype=int)
    renum[corners] = np.arange(len(corners))
    sk_mesh = skfem.MeshTri(mesh.nodes[corners].T, renum[mesh.elements[:, :3]].T)
    basis = skfem.Basis(sk_mesh, skfem.ElementVector(skfem.ElementTriP2()))
    lam_ps = E * NU / (1 - NU ** 2)
    mu = E / (2 * (1 + NU))
    k = T * skfem.asm(linear_elasticity(lam_ps, mu), basis)
    # Map our nodes to scikit-fem dofs by location: vertices, then facet mid-points.
    from scipy.spatial import cKDTree
    locs = np.hstack([sk_mesh.p, sk_mesh.p[:, sk_mesh.facets].mean(axis=1)]).T
    dofs = np.hstack([basis.nodal_dofs, basis.facet_dofs]).T        # (x dof, y dof) per loc
    in_elements = np.unique(mesh.elements)      # outline nodes inside the mount have none
    dist, which = cKDTree(locs).query(mesh.nodes[in_elements])
    assert dist.max() < 1e-12 and len(in_elements) == len(locs)
    ours = np.stack([2 * in_elements, 2 * in_elements + 1], axis=1).reshape(-1)
    dof_of = dofs[which].reshape(-1)
    f_sk = np.zeros(basis.N)
    f_sk[dof_of] = (model.K @ u)[ours]
    fixed = dof_of[np.repeat(mesh.clamped[in_elements], 2)]
    u_sk = skfem.solve(*skfem.condense(k, f_sk, D=fixed))
    assert np.max(np.abs(u_sk[dof_of] - u[ours])) < 1e-9 * np.max(np.abs(u))


def test_degenerate_problems_get_clear_errors():
    tool = parse_tool(CANTILEVER, 'cantilever')
    mesh = mesh_tool(tool, MeshConfig.of_size(0.004))
    free = Mesh(mesh.nodes, mesh.elements, mesh.thickness, np.zeros_like(mesh.clamped),
                mesh.boundary_edges)
    with pytest.raises(FeaError, match='no clamped material'):
        PlaneStressModel(free, tool.material)
    flat = mesh.nodes.copy()
    flat[:, 1] = 0.0
    with pytest.raises(FeaError, match='zero.*area'):
        PlaneStressModel(Mesh(flat, mesh.elements, mesh.thickness, mesh.clamped,
                              mesh.boundary_edges), tool.material)


def test_singular_stiffness_is_caught_by_the_residual():
    """A single clamped node leaves a rigid rotation free: the solve must refuse."""
    tool = parse_tool(CANTILEVER, 'cantilever')
    mesh = mesh_tool(tool, MeshConfig.of_size(0.004))
    one = np.zeros_like(mesh.clamped)
    one[int(np.argmin(np.linalg.norm(mesh.nodes - [0.0, 0.0], axis=1)))] = True
    with pytest.raises(FeaError, match='singular'):
        model = PlaneStressModel(Mesh(mesh.nodes, mesh.elements, mesh.thickness, one,
                                      mesh.boundary_edges), tool.material)
        f = np.zeros(model.n_dof)
        f[-1] = 1.0
        model.solve(f)
