"""The block-by-block product of the conditioned loads against the dense product."""

from lifespan_fea.banded import (active_columns, banded_product, BLOCK, in_blocks,
                                 MAX_ACTIVE_SHARE)
from lifespan_fea.bench import sliding_history
from lifespan_fea.reference import direct_stress_history
import numpy as np
import pytest
import scipy.sparse as sp


def _windows(rng, n_t=700, k=90, width=80):
    """Return loads whose columns are each non-zero over one window (a moving contact)."""
    w = np.zeros((n_t, k))
    for j in range(k):
        start = int(rng.integers(0, n_t - width))
        w[start:start + width, j] = rng.normal(size=width)
    return w


def test_a_moving_contact_takes_the_blocks_and_gives_the_dense_product(rng):
    w, b = _windows(rng), rng.normal(size=(90, 50))
    assert active_columns(w).mean() < MAX_ACTIVE_SHARE      # the block path is taken
    out = banded_product(w, b)
    ref = w @ b
    assert out.shape == ref.shape
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_blocks_of_no_load_are_zero_and_blocks_of_every_column_are_whole(rng):
    w = _windows(rng)
    w[:3 * BLOCK] = 0.0                                     # no contact at first
    w[-BLOCK:, :] = rng.normal(size=(BLOCK, w.shape[1]))    # every column at the end
    b = rng.normal(size=(w.shape[1], 7))
    out = banded_product(w, b)
    assert np.all(out[:3 * BLOCK] == 0.0)
    np.testing.assert_allclose(out, w @ b, rtol=1e-12, atol=1e-12 * np.abs(w @ b).max())


@pytest.mark.parametrize('case', ['sparse', 'short', 'dense', 'no columns'])
def test_other_loads_take_the_plain_product(rng, case):
    if case == 'sparse':
        w = sp.random(500, 40, density=0.05, random_state=1, format='csr')
    elif case == 'short':
        w = rng.normal(size=(2 * BLOCK, 40))
    elif case == 'dense':
        w = rng.normal(size=(600, 40))
    else:
        w = np.zeros((600, 0))
    b = rng.normal(size=(w.shape[1], 11))
    out = banded_product(w, b)
    assert isinstance(out, np.ndarray) and out.shape == (w.shape[0], 11)
    np.testing.assert_allclose(out, np.asarray(w @ b), rtol=1e-12, atol=1e-12)


def test_the_sliding_episode_takes_the_blocks_and_matches_the_direct_solve(tool1_model):
    history = sliding_history()
    w, _ = tool1_model.conditioned_load_matrix(history)
    assert active_columns(w).mean() < MAX_ACTIVE_SHARE
    fast = tool1_model.stress_history(history)
    direct = direct_stress_history(tool1_model, history)
    assert np.max(np.abs(fast - direct)) <= 1e-9 * np.max(np.abs(direct))


@pytest.mark.parametrize('n_t, block', [(700, 64), (640, 64), (1006, 8), (5, 8)])
def test_blocks_reduce_as_reduceat_does(rng, n_t, block):
    """The last, partial block counts its own rows only (reduceat over the starts)."""
    w = _windows(rng, n_t=max(n_t, 90), k=30, width=min(80, max(n_t, 90) - 1))[:n_t]
    starts = np.arange(0, n_t, block)
    blocks = in_blocks(w, block)
    assert blocks.shape == (len(starts), block, 30)
    assert np.array_equal(blocks.max(axis=1), np.maximum.reduceat(w, starts, axis=0))
    assert np.array_equal(blocks.min(axis=1), np.minimum.reduceat(w, starts, axis=0))
    assert np.array_equal(active_columns(w, block),
                          np.logical_or.reduceat(w != 0.0, starts, axis=0))
