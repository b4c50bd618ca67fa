"""Rainflow counting against ASTM E1049-85 and the independent ``rainflow`` package."""

import math

from lifespan_fea.damage import (cycle_damage, damage_bounds, DamageConfig, element_damage,
                                 max_damage, rul_from_damage)
from lifespan_fea.rainflow_count import cycle_arrays, extract_cycles, reversals
from lifespan_tools.tool import Material
import numpy as np
import pytest
import rainflow

# ASTM E1049-85 (2011), section 5.4.4, Fig. 6 and its table of counts.
ASTM_SERIES = [-2, 1, -3, 5, -1, 3, -4, 4, -2]
ASTM_COUNTS = {3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5}

MATERIAL = Material('test', 2.0e9, 0.35, 1000.0, 1e62, 8.0, 4.0e7)


def _counts(series):
    out = {}
    for rng, _, count, _, _ in extract_cycles(series):
        out[rng] = out.get(rng, 0.0) + count
    return out


def test_astm_example():
    assert _counts(ASTM_SERIES) == ASTM_COUNTS


def test_astm_example_matches_package():
    assert list(extract_cycles(ASTM_SERIES)) == list(rainflow.extract_cycles(ASTM_SERIES))


def test_reversals_match_package_with_plateaus():
    series = [0, 0, 1, 1, 1, 3, 3, 2, 2, 2, 5, 5, -1, -1]
    idx, val = reversals(series)
    assert list(zip(idx.tolist(), val.tolist())) == list(rainflow.reversals(series))


@pytest.mark.parametrize('kind', ['normal', 'integers', 'short'])
def test_ten_thousand_random_series_match_package(kind, rng):
    n_series = 10_000 if kind != 'short' else 2_000
    for _ in range(n_series):
        n = int(rng.integers(2, 6)) if kind == 'short' else int(rng.integers(2, 60))
        if kind == 'integers':
            series = rng.integers(-3, 4, size=n).astype(float)   # many ties and plateaus
        else:
            series = rng.normal(size=n)
        ours = extract_cycles(series)
        ref = list(rainflow.extract_cycles(series.tolist()))
        assert len(ours) == len(ref)
        for a, b in zip(ours, ref):
            assert a[2] == b[2] and a[3] == b[3] and a[4] == b[4]
            assert a[0] == pytest.approx(b[0], abs=1e-12)
            assert a[1] == pytest.approx(b[1], abs=1e-12)


def test_total_variation_is_conserved(rng):
    """The identity behind the pruning bound: sum 2 n r = total variation."""
    for _ in range(500):
        x = rng.normal(size=int(rng.integers(2, 80)))
        r, _, n = cycle_arrays(x)
        assert np.sum(2 * n * r) == pytest.approx(np.abs(np.diff(x)).sum(), rel=1e-12)


def test_miner_sum_by_hand():
    # Series 0 -> 20 MPa -> 0 -> 20 MPa -> 0: one full cycle of 20 MPa inside, and the
    # residue 0, 20, 0 as two half cycles of 20 MPa: 2 cycles of 20 MPa in all.
    mpa = 1e6
    series = np.array([0, 20, 0, 20, 0]) * mpa
    n_fail = 1e62 * (20 * mpa) ** -8.0
    assert element_damage(series, MATERIAL) == pytest.approx(2.0 / n_fail, rel=1e-12)
    # Two ranges: 10 MPa half cycle plus 30 MPa half cycle (0 -> 10 -> -20... in vm >= 0).
    r = np.array([10.0, 30.0]) * mpa
    expected = 0.5 / (1e62 * r[0] ** -8) + 0.5 / (1e62 * r[1] ** -8)
    assert cycle_damage(r, np.zeros(2), np.array([0.5, 0.5]), MATERIAL) == \
        pytest.approx(expected, rel=1e-12)


def test_rul_of_damage():
    eta = rul_from_damage(np.array([0.5, 0.01, 0.0]))
    assert eta[0] == pytest.approx(1.0) and eta[1] == pytest.approx(99.0)
    assert math.isinf(eta[2]) and eta[2] > 0


def test_no_load_no_damage():
    assert element_damage(np.zeros(10), MATERIAL) == 0.0
    d, e, _ = max_damage(np.zeros((10, 5)), MATERIAL)
    assert d == 0.0 and e == -1


def test_goodman_and_endurance_limit_are_opt_in():
    mpa = 1e6
    series = np.array([5, 25, 5, 25, 5]) * mpa  # mean 15 MPa, range 20 MPa
    plain = element_damage(series, MATERIAL)
    goodman = element_damage(series, MATERIAL, DamageConfig(goodman=True))
    # r_eq = 20 / (1 - 15/40) = 32 MPa
    assert goodman / plain == pytest.approx((32.0 / 20.0) ** 8, rel=1e-9)
    assert element_damage(series, MATERIAL, DamageConfig(endurance_limit_pa=21 * mpa)) == 0.0
    assert element_damage(series, MATERIAL, DamageConfig(endurance_limit_pa=19 * mpa)) == \
        pytest.approx(plain)


@pytest.mark.parametrize('config', [DamageConfig(), DamageConfig(goodman=True),
                                    DamageConfig(endurance_limit_pa=8e6)])
def test_bounds_hold_and_pruned_max_is_exact(config, rng):
    for _ in range(30):
        hist = np.abs(rng.normal(size=(int(rng.integers(3, 60)), 40))) * 1e7
        exact = np.array([element_damage(hist[:, e], MATERIAL, config) for e in range(40)])
        bounds = damage_bounds(hist, MATERIAL, config)
        assert np.all(bounds >= exact * (1 - 1e-12))
        d, e, visited = max_damage(hist, MATERIAL, config)
        assert d == exact.max() and (d == 0 or e == int(np.argmax(exact)))
        assert visited <= 40


def test_hysteresis_gate_drops_only_small_excursions():
    """Worked by hand: the ripples (0.1) go, the 10 and the 5 stay."""
    from lifespan_fea.rainflow_count import hysteresis
    series = np.array([0, 10, 9.9, 10, 0, 0.1, 0, 5, 0], dtype=float)
    idx, val = hysteresis(*reversals(series), 0.5)
    assert val.tolist() == [0, 10, 0, 5, 0] and idx.tolist() == [0, 1, 4, 7, 8]
    ours = [c[:3] for c in extract_cycles(series, gate=0.5)]
    theirs = [c[:3] for c in rainflow.extract_cycles([0, 10, 0, 5, 0])]
    assert sorted(ours) == sorted(theirs)
    assert extract_cycles(series, gate=0.0) == list(rainflow.extract_cycles(series))
