"""
The product of a conditioned load matrix with the basis rows, skipping its zero blocks.

A history's nodal loads ``W`` (T', k) are non-zero only while a contact is near the
node: in a history whose contact moves along the outline, each column is a window of
time (widened by the low-pass kernel), and a block of 64 samples touches about a fifth of
the k columns (the benchmark episode: 29 of 146). The stresses ``W @ B`` are computed
block by block, each block with its own columns only. Left out are exact zeros only, so
every entry sums the same non-zero products; BLAS may add them in another order, so the
result equals the dense product to rounding (to the bit on the benchmark episode). A
history whose contacts stay put (most columns active in every block), or a short one,
takes the dense product as it is.
"""

import numpy as np
import scipy.sparse as sp

#: Samples per block.
BLOCK = 64
#: Below this share of the columns active in a block (on average), blocks pay off.
MAX_ACTIVE_SHARE = 0.6


def in_blocks(w: np.ndarray, block: int) -> np.ndarray:
    """
    Return ``w`` (T, k) as (ceil(T / block), block, k): consecutive blocks of rows.

    A last, partial block is filled up with copies of the last row, so each block's
    maximum, minimum and "any" are those of its own rows (what ``ufunc.reduceat`` over
    the block starts gives, several times faster).
    """
    n, k = w.shape
    n_blocks = -(-n // block)
    pad = n_blocks * block - n
    if pad:
        w = np.concatenate([w, np.repeat(w[-1:], pad, axis=0)])
    return w.reshape(n_blocks, block, k)


def active_columns(w: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """Return (n_blocks, k) True where a column of ``w`` has a non-zero in the block."""
    return in_blocks(w != 0.0, block).any(axis=1)


def banded_product(w, b: np.ndarray, block: int = BLOCK) -> np.ndarray:
    """
    Return ``W @ B`` as a dense (T', m) array, block by block where that saves work.

    :param w: (T', k) loads, dense or sparse (a sparse one is multiplied as it is).
    :param b: (k, m) dense basis rows.
    """
    if sp.issparse(w):
        return np.asarray(w @ b)
    n_t, k = w.shape
    if n_t <= 2 * block or k == 0:
        return w @ b
    active = active_columns(w, block)
    if active.mean() > MAX_ACTIVE_SHARE:
        return w @ b
    out = np.empty((n_t, b.shape[1]))
    for i, cols in enumerate(active):
        rows = slice(i * block, min((i + 1) * block, n_t))
        used = np.flatnonzero(cols)
        if len(used) == 0:
            out[rows] = 0.0
        elif len(used) == k:
            out[rows] = w[rows] @ b
        else:
            out[rows] = w[rows, used] @ b[used]
    return out
