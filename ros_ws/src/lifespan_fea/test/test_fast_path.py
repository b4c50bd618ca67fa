"""The precomputed fast path against the direct solve, and the exact pruned minimum."""

import math

from lifespan_fea.bench import sliding_history
from lifespan_fea.bounds import interval_bounds, load_bounds
from lifespan_fea.damage import all_damage
from lifespan_fea.reference import direct_stress_history
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_tools.history import HistoryError, LoadHistory
from lifespan_tools.tool import parse_tool, TOOLS_DIR
import numpy as np
import pytest


def _random_history(model, rng, n_samples=60, max_contacts=3, interior=True):
    """Random contacts on the outline (and, optionally, inside the plate)."""
    be = model.mesh.boundary_edges
    nodes = model.mesh.nodes
    time, sample, point, force = np.sort(rng.uniform(0, 3, n_samples)), [], [], []
    for t in range(n_samples):
        for _ in range(int(rng.integers(0, max_contacts + 1))):
            if interior and rng.random() < 0.2:
                xy = model.mesh.centroids[int(rng.integers(model.mesh.n_elements))]
            else:
                e = be[int(rng.integers(len(be)))]
                s = rng.random()
                xy = nodes[e[0]] * (1 - s) + nodes[e[1]] * s
            sample.append(t)
            point.append([xy[0], xy[1], 0.0])
            force.append([*rng.normal(scale=15.0, size=2), 0.0])
    return LoadHistory.from_arrays(time, np.array(sample, dtype=np.int64),
                                   np.array(point).reshape(-1, 3),
                                   np.array(force).reshape(-1, 3))


def test_fast_stress_history_equals_direct_solve(tool1_model, rng):
    for _ in range(3):
        history = _random_history(tool1_model, rng)
        fast = tool1_model.stress_history(history)
        direct = direct_stress_history(tool1_model, history)
        assert np.max(np.abs(fast - direct)) <= 1e-9 * np.max(np.abs(direct))


def test_sliding_episode_equals_direct_solve(tool1_model):
    history = sliding_history()
    fast = tool1_model.stress_history(history)
    direct = direct_stress_history(tool1_model, history)
    assert np.max(np.abs(fast - direct)) <= 1e-9 * np.max(np.abs(direct))


@pytest.mark.parametrize('contacts', [1, 3])
def test_pruned_rul_is_exact(tool1_model, rng, contacts):
    for _ in range(5):
        history = _random_history(tool1_model, rng, n_samples=80, max_contacts=contacts,
                                  interior=contacts > 1)
        full = all_damage(tool1_model.measure_history(history), tool1_model.tool.material)
        direct = all_damage(tool1_model.element_measure.measure_of(
            direct_stress_history(tool1_model, history)), tool1_model.tool.material)
        assert np.allclose(full, direct, rtol=1e-9, atol=1e-12 * full.max())
        result = estimate_rul(tool1_model, history)
        assert result.max_damage == full.max()
        assert result.weakest_element == int(np.argmax(full))
        assert result.rul == pytest.approx(1.0 / full.max() - 1.0, rel=1e-12)
        assert result.n_rainflow < tool1_model.mesh.n_elements


def test_pruning_skips_most_elements_on_a_sliding_push(tool1_model):
    result = estimate_rul(tool1_model, sliding_history())
    assert result.n_rainflow <= 0.05 * tool1_model.mesh.n_elements
    full = estimate_rul(tool1_model, sliding_history(), full_map=True)
    assert result.max_damage == full.max_damage and result.rul == full.rul


def test_no_load_means_no_damage(tool1_model):
    history = LoadHistory.from_arrays([0.0, 0.5, 1.0], np.zeros(0, dtype=np.int64),
                                      np.zeros((0, 3)), np.zeros((0, 3)))
    result = estimate_rul(tool1_model, history, full_map=True)
    assert result.max_damage == 0.0 and math.isinf(result.rul) and result.rul > 0
    assert not np.isnan(result.element_damage).any() and result.element_damage.max() == 0.0


def test_loads_on_the_clamped_part_do_nothing(tool1_model):
    history = LoadHistory.from_arrays([0.0, 1.0], [1, 1], [[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]],
                                      [[5.0, 5.0, 0.0], [-20.0, 0.0, 0.0]])
    assert estimate_rul(tool1_model, history).max_damage == 0.0


def test_points_off_the_tool_are_rejected(tool1_model):
    history = LoadHistory.from_arrays([0.0, 1.0], [1], [[0.0, 0.30, 0.0]], [[1.0, 0.0, 0.0]])
    with pytest.raises(ValueError, match='off the tool'):
        estimate_rul(tool1_model, history)


NO_CONTACT = ([], np.zeros((0, 3)), np.zeros((0, 3)))
ONE = [1]


@pytest.mark.parametrize('args,message', [
    (([0.0],) + NO_CONTACT, '1 sample'),
    (([],) + NO_CONTACT, '0 sample'),
    (([0.0, 1.0, 0.5],) + NO_CONTACT, 'backwards'),
    (([0.0, math.nan],) + NO_CONTACT, 'NaN'),
    (([0.0, 1.0], ONE, [[0.0, 0.17, math.inf]], [[1, 0, 0]]), 'point'),
    (([0.0, 1.0], ONE, [[0.0, 0.17, 0.0]], [[math.nan, 0, 0]]), 'force'),
    (([0.0, 1.0], [2], [[0.0, 0.17, 0.0]], [[1, 0, 0]]), 'sample indices'),
])
def test_bad_histories_are_rejected(args, message):
    with pytest.raises(HistoryError, match=message):
        LoadHistory.from_arrays(*args)


def test_cache_round_trip_and_key(tmp_path, rng):
    text = (TOOLS_DIR / 'tool4.yaml').read_text()
    first = ToolModel(parse_tool(text, 'a'), cache_dir=tmp_path)
    assert not first.loaded_from_cache and first.cache_path.exists()
    again = ToolModel(parse_tool(text, 'b'), cache_dir=tmp_path)
    assert again.loaded_from_cache
    history = _random_history(first, rng, interior=False)
    assert estimate_rul(first, history).rul == estimate_rul(again, history).rul
    edited = ToolModel(parse_tool(text.replace('0.005', '0.0051', 1), 'c'), cache_dir=tmp_path)
    assert not edited.loaded_from_cache and edited.cache_path != first.cache_path
    # A corrupt cache file is not trusted: it is recomputed.
    first.cache_path.write_bytes(b'not an npz')
    assert not ToolModel(parse_tool(text, 'd'), cache_dir=tmp_path).loaded_from_cache


def test_the_basis_does_not_depend_on_the_blas_thread_count(tmp_path):
    """
    Prepared under two BLAS threads or one, the cached basis is the same, byte for byte.

    Without the one-thread preparation the two differ by ~1e-12 relative (OpenBLAS splits
    its sums by the thread count), and so does every RUL computed from them.
    """
    from threadpoolctl import threadpool_limits
    text = (TOOLS_DIR / 'tool1.yaml').read_text()
    files = []
    for threads in (2, 1):
        with threadpool_limits(limits=threads):
            model = ToolModel(parse_tool(text, 'tool1'), cache_dir=tmp_path / str(threads))
        assert not model.loaded_from_cache
        files.append(model.cache_path.read_bytes())
    assert files[0] == files[1]


def _edge_walk(model, rng, n=60):
    """Walk a contact along one outline edge, then over the corner onto the next."""
    mesh = model.mesh
    be = mesh.boundary_edges
    free = ~mesh.clamped[be[:, 0]] & ~mesh.clamped[be[:, 1]]
    while True:
        k = int(rng.choice(np.nonzero(free)[0]))
        nxt = np.nonzero((be[:, 0] == be[k, 1]) & free)[0]
        if len(nxt):
            break
    a, b, c = mesh.nodes[be[k, 0]], mesh.nodes[be[k, 1]], mesh.nodes[be[nxt[0], 1]]
    s = np.linspace(0.02, 1.98, n)
    pts = np.where(s[:, None] < 1, a + s[:, None] * (b - a), b + (s[:, None] - 1) * (c - b))
    f = rng.normal(0, 10, (n, 2)) + rng.normal(0, 10, 2)
    return LoadHistory.from_arrays(np.arange(n) / 240.0, np.arange(n),
                                   np.column_stack([pts, np.zeros(n)]),
                                   np.column_stack([f, np.zeros(n)]))


@pytest.mark.parametrize('measure,mode', [('signed', 'lowpass'), ('signed', 'raw'),
                                          ('von_mises', 'lowpass'), ('von_mises', 'raw')])
def test_every_damage_bound_holds_on_adversarial_histories(tool1_model, cache_dir, rng,
                                                           measure, mode):
    """Element by element: the pruning bound >= the exact damage (same and adjacent edges)."""
    from lifespan_fea.conditioning import ConditioningConfig
    from lifespan_fea.rul import FeaConfig
    model = ToolModel(tool1_model.tool, FeaConfig(
        measure=measure, conditioning=ConditioningConfig(mode=mode)), cache_dir=cache_dir)
    for _ in range(4):
        history = _edge_walk(model, rng)
        bounds = load_bounds(model.episode_loads(history))
        exact = all_damage(model.measure_history(history), model.tool.material)
        assert exact.max() > 0
        assert np.all(bounds >= exact), np.max(exact / np.where(bounds > 0, bounds, 1e-300))
        result = estimate_rul(model, history)
        assert result.max_damage == pytest.approx(exact.max(), rel=1e-9)


@pytest.mark.parametrize('mode', ['lowpass', 'raw'])
def test_the_series_interval_bound_holds_on_adversarial_histories(tool1_model, cache_dir, rng,
                                                                  mode):
    """Element by element, outline and interior: the interval bound >= the exact damage."""
    from lifespan_fea.conditioning import ConditioningConfig
    from lifespan_fea.rul import FeaConfig
    model = ToolModel(tool1_model.tool, FeaConfig(conditioning=ConditioningConfig(mode=mode)),
                      cache_dir=cache_dir)
    inside = np.isnan(model.functionals[:, 0])
    for _ in range(4):
        history = _edge_walk(model, rng)
        loads = model.episode_loads(history)
        exact = all_damage(model.measure_history(history), model.tool.material)
        for segment in (1, 5, 16, 64):
            bounds = interval_bounds(loads, segment)
            assert np.all(bounds >= exact), (segment, np.max(
                exact / np.where(bounds > 0, bounds, 1e-300)))
        # It prunes: far fewer elements than the whole mesh can beat the maximum.
        assert (exact[inside] > 0).any()
        assert np.sum(interval_bounds(loads) > exact.max()) < 0.5 * len(exact)


def test_signed_stress_counts_a_press_pull_reversal_in_full(tool1_model):
    """The same push, then the same pull: a full range, 2^b the damage of half of it."""
    from lifespan_fea.conditioning import ConditioningConfig
    from lifespan_fea.rul import FeaConfig
    raw_signed = ToolModel(tool1_model.tool, FeaConfig(
        conditioning=ConditioningConfig(mode='raw')), cache_dir=None)
    raw_vm = ToolModel(tool1_model.tool, FeaConfig(
        conditioning=ConditioningConfig(mode='raw'), measure='von_mises'), cache_dir=None)
    t = np.arange(4) * 1.0
    f = np.array([[0.0, 0.0], [0.0, -10.0], [0.0, 10.0], [0.0, 0.0]])
    history = LoadHistory.from_arrays(t, [1, 2], [[0.0, 0.17, 0.0]] * 2,
                                      np.column_stack([f[1:3], np.zeros(2)]))
    e = estimate_rul(raw_signed, history).weakest_element
    s = raw_signed.measure_history(history, np.array([e]))[:, 0]
    assert s[1] == pytest.approx(-s[2], rel=1e-12) and abs(s[1]) > 0
    vm = raw_vm.measure_history(history, np.array([e]))[:, 0]
    assert vm[1] == pytest.approx(vm[2], rel=1e-12)
    # On the traction-free outline the state is uniaxial: |sigma_t| is von Mises there.
    assert abs(s[1]) == pytest.approx(vm[1], rel=0.05)
    d_signed = estimate_rul(raw_signed, history).max_damage
    d_vm = estimate_rul(raw_vm, history).max_damage
    assert d_signed > 50 * d_vm              # 2^8 = 256 for an exactly uniaxial state


def test_unique_rows_equals_numpy_unique(rng):
    from lifespan_fea.bounds import unique_rows
    for n, k, top in ((1, 6, 3), (200, 6, 4), (500, 3, 50)):
        a = rng.integers(-1, top, size=(n, k))
        keys, inverse = unique_rows(a)
        ref_keys, ref_inverse = np.unique(a, axis=0, return_inverse=True)
        assert np.array_equal(keys, ref_keys)
        assert np.array_equal(inverse, ref_inverse.reshape(-1))


def test_measure_from_the_loads_equals_the_measure_of_the_stresses(tool1_model, rng):
    """Outline columns formed before the product, interior after: the same series."""
    history = _random_history(tool1_model, rng, n_samples=80)
    wmat, rows = tool1_model.conditioned_load_matrix(history)
    inside = np.nonzero(np.isnan(tool1_model.functionals[:, 0]))[0]
    outline = np.nonzero(~np.isnan(tool1_model.functionals[:, 0]))[0]
    # Mixed and shuffled: the result keeps the order asked for.
    elements = rng.permutation(np.concatenate([inside[:40], outline[:40]]))
    for el in (elements, outline[:10], inside[:10]):
        measure = tool1_model.element_measure
        fast = measure.measure_from(wmat, rows, el)
        ref = measure.measure_of(measure.stresses_from(wmat, rows, el), el)
        assert fast.shape == ref.shape
        assert np.max(np.abs(fast - ref)) <= 1e-12 * np.max(np.abs(ref))


def test_the_conditioning_is_kept_per_sample_times(tool1_model, rng):
    """The same times give the same matrix object; other times a matrix of their own."""
    from lifespan_fea.conditioning import conditioning_matrix
    from lifespan_fea.rul import CONDITIONING_KEPT
    a = _random_history(tool1_model, rng)
    b = _random_history(tool1_model, rng)
    ca, grid_a = tool1_model.conditioning(a)
    assert tool1_model.conditioning(a)[0] is ca
    cb, grid_b = tool1_model.conditioning(b)
    ref, ref_grid = conditioning_matrix(b.time, tool1_model.cutoff_hz,
                                        tool1_model.config.conditioning.resample_hz)
    assert np.array_equal(grid_b, ref_grid) and (cb != ref).nnz == 0
    assert cb.shape != ca.shape or (cb != ca).nnz > 0
    # A bounded number is kept: the oldest goes first.
    for _ in range(CONDITIONING_KEPT):
        tool1_model.conditioning(_random_history(tool1_model, rng, n_samples=5))
    assert tool1_model.conditioning(a)[0] is not ca
