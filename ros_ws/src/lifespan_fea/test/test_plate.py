"""The Morley plate against beam theory and against scikit-fem's ElementTriMorley."""

from lifespan_fea.mesh import mesh_tool, MeshConfig
from lifespan_fea.plate import PlateModel
from lifespan_tools.tool import parse_tool
import numpy as np
import pytest

L, H, T, E = 0.100, 0.010, 0.005, 2.0e9
STRIP = """
name: strip
thickness: %g
material: {youngs_modulus_pa: 2.0e9, poissons_ratio: %g, density_kg_m3: 1000,
           basquin_a: 1e62, basquin_b: 8}
regions:
  - polygon: [[-0.005, -0.005], [0.1, -0.005], [0.1, 0.005], [-0.005, 0.005]]
mount:
  polygon: [[-0.01, -0.006], [0.0, -0.006], [0.0, 0.006], [-0.01, 0.006]]
"""


def _strip(nu, h):
    tool = parse_tool(STRIP % (T, nu), 'strip')
    mesh = mesh_tool(tool, MeshConfig.of_size(h))
    return tool, mesh


def _tip_load(mesh, n_dof, load):
    corners = np.unique(mesh.elements[:, :3])
    tip = corners[np.abs(mesh.nodes[corners, 0] - L) < 1e-9]
    f = np.zeros(n_dof)
    f[tip] = load / len(tip)
    return f, tip


@pytest.mark.parametrize('nu', [0.0, 0.35])
def test_the_clamped_strip_matches_beam_theory_and_converges(nu):
    """Tip load P: delta = P L^3 / (3 E I), surface stress 6 M / (w t^2), M = P (L - x)."""
    load = 1.0
    inertia = H * T ** 3 / 12
    delta_beam = load * L ** 3 / (3 * E * inertia)
    deltas, spreads = [], []
    for h in (0.005, 0.0025, 0.00125):
        tool, mesh = _strip(nu, h)
        plate = PlateModel(mesh, tool.material)
        f, tip = _tip_load(mesh, plate.n_dof, load)
        u = plate.solve(f)
        deltas.append(u[tip].mean() / delta_beam)
        stress = plate.surface_stress(u)
        centre = mesh.nodes[mesh.elements[:, :3]].mean(axis=1)
        middle = (centre[:, 0] > 0.2 * L) & (centre[:, 0] < 0.8 * L)
        expect = 6 * load * (L - centre[middle, 0]) / (H * T ** 2)
        ratio = -stress[middle, 0] / expect          # the +t/2 face is in compression
        assert abs(np.median(ratio) - 1.0) < 0.01
        spreads.append(np.max(np.abs(ratio - 1.0)))
        # The lower face has the opposite stress.
        assert np.allclose(plate.surface_stress(-u), -stress)
    assert all(abs(d - 1.0) < 0.03 for d in deltas), deltas
    assert spreads[2] < spreads[1] < spreads[0]      # element stresses converge
    assert abs(deltas[2] - deltas[1]) < abs(deltas[1] - deltas[0]) + 1e-4


def test_the_same_triangulation_in_scikit_fem_gives_the_same_deflections():
    """scikit-fem's ElementTriMorley with the Kirchhoff form: the same discrete solution."""
    skfem = pytest.importorskip('skfem')
    from skfem.helpers import dd, ddot, eye, trace
    nu = 0.35
    tool, mesh = _strip(nu, 0.0025)
    plate = PlateModel(mesh, tool.material)
    f, tip = _tip_load(mesh, plate.n_dof, 1.0)
    ours = plate.solve(f)
    corners = np.unique(mesh.elements[:, :3])
    triangles = np.searchsorted(corners, mesh.elements[:, :3])     # corners renumbered
    sk_mesh = skfem.MeshTri(mesh.nodes[corners].T.copy(), triangles.T.copy())
    basis = skfem.Basis(sk_mesh, skfem.ElementTriMorley())

    @skfem.BilinearForm
    def bending(u, v, w):
        def moment(k):
            return E / (1 + nu) * (k + nu / (1 - nu) * eye(trace(k), 2))
        return T ** 3 / 12 * ddot(moment(dd(u)), dd(v))
    k = bending.assemble(basis)
    load = np.zeros(basis.N)
    tip_dofs = basis.nodal_dofs[0, np.searchsorted(corners, tip)]
    load[tip_dofs] = 1.0 / len(tip)
    clamped = basis.get_dofs(lambda x: x[0] <= 1e-9).all()
    theirs = skfem.solve(*skfem.condense(k, load, D=clamped))
    w_ours = ours[corners]
    w_theirs = theirs[basis.nodal_dofs[0]]
    err = np.max(np.abs(w_ours - w_theirs)) / np.max(np.abs(w_theirs))
    print('max rel. difference to scikit-fem: %.2e' % err)
    assert err <= 1e-6


def test_a_point_load_inside_an_element_is_consistent():
    """The load vector of a point force gives the work w(p) F for any dofs."""
    tool, mesh = _strip(0.3, 0.005)
    plate = PlateModel(mesh, tool.material)
    rng = np.random.default_rng(4)
    e = 17
    bary = rng.dirichlet([1, 1, 1])
    point = bary @ mesh.nodes[mesh.elements[e, :3]]
    f = plate.point_loads(np.array([e]), point[None, :], np.array([2.5]))
    u = rng.normal(size=plate.n_dof)
    # w at the point from the element's quadratic: the same basis, evaluated directly.
    local = point - plate.origin[e]
    mono = np.array([1, local[0], local[1], local[0] ** 2, local[0] * local[1], local[1] ** 2])
    w = mono @ plate.coeff[e] @ u[mesh.elements[e]]
    assert f @ u == pytest.approx(2.5 * w, rel=1e-12)
    # A load at a corner node is that node's w only.
    corner = mesh.elements[e, 0]
    f_corner = plate.point_loads(np.array([e]), mesh.nodes[corner][None, :], np.array([1.0]))
    assert f_corner[corner] == pytest.approx(1.0) and np.sum(np.abs(f_corner)) == \
        pytest.approx(1.0)


def test_the_load_of_an_offset_in_plane_force_is_its_work_on_the_slopes():
    """F at height z: f . u = F_z w(p) - z (F_x w_x(p) + F_y w_y(p)) for any dofs u."""
    from lifespan_fea.bending import plate_load_matrix
    from lifespan_tools.history import LoadHistory
    tool, mesh = _strip(0.3, 0.005)
    plate = PlateModel(mesh, tool.material)
    rng = np.random.default_rng(8)
    e = 23
    point = rng.dirichlet([1, 1, 1]) @ mesh.nodes[mesh.elements[e, :3]]
    assert plate.containing_elements(point[None, :])[0] == e
    force, z = np.array([3.0, -2.0, 1.5]), 0.0025
    history = LoadHistory.from_arrays([0.0, 0.1], [1], [[point[0], point[1], z]], [force])
    f = plate_load_matrix(plate, history)[1]
    u = rng.normal(size=plate.n_dof)
    local = point - plate.origin[e]
    x, y = local
    c = plate.coeff[e] @ u[mesh.elements[e]]                 # the quadratic's coefficients
    w = c @ [1, x, y, x * x, x * y, y * y]
    wx, wy = c @ [0, 1, 0, 2 * x, y, 0], c @ [0, 0, 1, 0, x, 2 * y]
    assert f @ u == pytest.approx(force[2] * w - z * (force[0] * wx + force[1] * wy),
                                  rel=1e-10)


def test_bending_adds_nothing_without_normal_loads_and_governs_a_normal_push(tmp_path):
    """In-plane loads at the mid-plane: the same damage. A normal push: bending stress."""
    from lifespan_fea.bending import bending_stress_history, damage_with_bending
    from lifespan_fea.rul import FeaConfig, ToolModel
    from lifespan_tools.history import LoadHistory
    tool, _ = _strip(0.35, 0.0025)
    model = ToolModel(tool, FeaConfig(mesh=MeshConfig.of_size(0.0025)), cache_dir=tmp_path)
    t = np.linspace(0.0, 2.0, 200)
    push = 1.0 + np.sin(2 * np.pi * t)
    tip = np.column_stack([np.full(200, L), np.zeros(200), np.zeros(200)])
    in_plane = LoadHistory.from_arrays(t, np.arange(200), tip,
                                       np.column_stack([0 * push, -push, 0 * push]))
    result = damage_with_bending(model, in_plane)
    assert np.allclose(result.combined, result.membrane, rtol=1e-9, atol=0)
    normal = LoadHistory.from_arrays(t, np.arange(200), tip,
                                     np.column_stack([0 * push, 0 * push, push]))
    bending = bending_stress_history(model, PlateModel(model.mesh, tool.material), normal)
    centre = model.mesh.nodes[model.mesh.elements[:, :3]].mean(axis=1)
    middle = np.nonzero((centre[:, 0] > 0.3 * L) & (centre[:, 0] < 0.7 * L))[0]
    peak = np.argmax(np.abs(bending[0, :, middle[0]]))
    ratio = -bending[0, peak, middle] / (6 * (L - centre[middle, 0]) / (H * T ** 2))
    # The conditioned push's peak, about 2 N: the beam stress per newton times it.
    assert np.allclose(ratio / ratio.mean(), 1.0, atol=0.06) and 1.7 < ratio.mean() < 2.01
    only = damage_with_bending(model, normal)
    assert only.membrane.max() == 0.0 and only.combined.max() > 0.0


def _normal_history(tool_id, seed=0, n=240):
    """Return a push along the top edge with a normal share and an offset from mid-plane."""
    from lifespan_fea.bench import sliding_history
    from lifespan_tools.history import LoadHistory
    from lifespan_tools.tool import load_tool
    base = sliding_history(n, n / 100.0)
    rng = np.random.default_rng(seed)
    tool = load_tool(tool_id)
    # The top edge of this tool: the outline's highest points at each x.
    boundary = np.asarray(tool.solid.exterior.coords)
    top = boundary[boundary[:, 1] > boundary[:, 1].max() - 1e-6]
    x = np.linspace(top[:, 0].min() + 0.01, top[:, 0].max() - 0.01, n)
    t = base.time
    half = 0.5 * min(r.thickness_m for r in tool.regions)
    point = np.column_stack([x, np.full(n, top[0, 1]), half * np.sin(2 * np.pi * t / 1.3)])
    force = base.force.copy()
    force[:, 2] = (0.2 + 0.2 * rng.random()) * -force[:, 1] * np.sin(2 * np.pi * t / 0.7)
    return LoadHistory.from_arrays(t, np.arange(n), point, force)


@pytest.fixture(scope='module', params=['tool1', 'tool2'])
def plate_model(request, tmp_path_factory):
    from lifespan_fea.rul import FeaConfig, ToolModel
    return ToolModel.from_id(request.param, FeaConfig(model='plate'),
                             cache_dir=tmp_path_factory.mktemp('plate-cache'))


def test_the_fast_plate_estimate_is_the_exact_bending_reference(plate_model):
    """The pruned search with bending: the unpruned reference's damage and element, 1e-9."""
    from lifespan_fea.bending import damage_with_bending
    from lifespan_fea.rul import estimate_rul
    for seed in (0, 1):
        history = _normal_history(plate_model.tool.name, seed)
        exact = damage_with_bending(plate_model, history)
        assert exact.combined.max() > 1.5 * exact.membrane.max()     # bending counts here
        fast = estimate_rul(plate_model, history)
        assert fast.max_damage == pytest.approx(exact.combined.max(), rel=1e-9)
        assert fast.weakest_element == int(np.argmax(exact.combined))
        assert fast.n_rainflow < plate_model.mesh.n_elements // 4
        full = estimate_rul(plate_model, history, full_map=True)
        # Element by element to 1e-6 of each (the largest, above, to 1e-9). An element's
        # damage is an 8th power of stresses summed from in-plane and bending columns in
        # another order on each path, and the last digits follow the CPU: on a 2-core AMD
        # EPYC machine (2026-12-21) Tool2's element 15 differed by 6.0e-8 of itself
        # (2.3e-8 of the largest); on the machines before, rtol 1e-8 passed. A pruning or
        # face error moves a damage by its whole size.
        assert np.allclose(full.element_damage, exact.combined, rtol=1e-6,
                           atol=1e-9 * exact.combined.max())


def test_the_plate_model_without_normal_loads_is_the_plane_stress_model(plate_model, tmp_path):
    """In-plane loads at the mid-plane do no bending: the same RUL as plane stress."""
    from lifespan_fea.rul import estimate_rul, ToolModel
    from lifespan_tools.history import LoadHistory
    history = _normal_history(plate_model.tool.name)
    point, force = history.point.copy(), history.force.copy()
    point[:, 2], force[:, 2] = 0.0, 0.0
    flat = LoadHistory.from_arrays(history.time, history.sample, point, force)
    plane = ToolModel(plate_model.tool, cache_dir=tmp_path)
    assert estimate_rul(plate_model, flat).max_damage == pytest.approx(
        estimate_rul(plane, flat).max_damage, rel=1e-9)


def test_the_model_is_checked_and_keyed_in_the_cache(tmp_path):
    """An unknown model is refused; plate and plane stress never share a cache file."""
    from lifespan_fea.rul import FeaConfig, ToolModel
    from lifespan_fea.service import FeaServiceConfig
    with pytest.raises(ValueError, match='model must be one of'):
        FeaConfig(model='shell')
    with pytest.raises(ValueError, match='model must be one of'):
        FeaServiceConfig(model='3d')
    tool, _ = _strip(0.35, 0.005)
    plane = ToolModel(tool, FeaConfig(mesh=MeshConfig.of_size(0.005)), cache_dir=tmp_path)
    plate = ToolModel(tool, FeaConfig(mesh=MeshConfig.of_size(0.005), model='plate'),
                      cache_dir=tmp_path)
    assert plane.cache_path != plate.cache_path and plate.cache_path.exists()
    again = ToolModel(tool, FeaConfig(mesh=MeshConfig.of_size(0.005), model='plate'),
                      cache_dir=tmp_path)
    assert again.loaded_from_cache
    assert again.basis.n_rows == plate.basis.n_rows > plane.basis.n_rows
    assert np.array_equal(again.basis.table, plate.basis.table)
