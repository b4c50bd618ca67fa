"""
Rainflow cycle counting to ASTM E1049-85 (2011), section 5.4.4.

The pipeline reads as the standard: ``reversals -> extract_cycles``. Half cycles count 0.5
and the residue is counted as half cycles, exactly as the ``rainflow`` package (3.x) does;
the first and last points of a series are treated as reversals. The reversal step is
vectorised with numpy; the stack pass runs over reversals only.
"""

from typing import List, Tuple

import numpy as np


def reversals(series: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """
    Reversal points of a series: (indices, values).

    A reversal is where the first difference changes sign; runs of equal values count
    once (at their first sample, as the ``rainflow`` package), and the first and last
    points are always reversals.
    """
    x = np.asarray(series, dtype=float).ravel()
    n = len(x)
    if n < 2:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    # Keep x[0], x[1] and every later sample that differs from its predecessor.
    keep = np.ones(n, dtype=bool)
    keep[2:] = x[2:] != x[1:-1]
    idx = np.nonzero(keep)[0]
    c = x[idx]
    d = np.diff(c)
    turn = np.nonzero(d[:-1] * d[1:] < 0)[0] + 1
    # The sample that follows a turning point in the compressed series is where the
    # package reports it (the index of the point *after* the run, minus one).
    out_idx = np.concatenate([[0], idx[turn + 1] - 1, [n - 1]])
    out_val = np.concatenate([[x[0]], c[turn], [x[-1]]])
    return out_idx, out_val


def hysteresis(idx: np.ndarray, val: np.ndarray, gate: float) -> Tuple[np.ndarray, np.ndarray]:
    """
    Drop the reversals of excursions smaller than ``gate`` (hysteresis filtering).

    A turn is confirmed only once the series has come back from its extreme by at least
    ``gate``; the first and last points are kept. No range grows and the total variation
    does not grow, so the damage bounds stay valid; ``gate`` <= 0 keeps every reversal.
    """
    if gate <= 0.0 or len(val) < 3:
        return idx, val
    keep = [0]
    ext, up = 0, None
    for k in range(1, len(val)):
        x = val[k]
        if up is None:
            if abs(x - val[0]) >= gate:
                up, ext = bool(x > val[0]), k
            continue
        if (x > val[ext]) if up else (x < val[ext]):
            ext = k
        elif abs(x - val[ext]) >= gate:
            keep.append(ext)
            up, ext = not up, k
    if up is not None and ext != keep[-1]:
        keep.append(ext)
    if keep[-1] != len(val) - 1:
        keep.append(len(val) - 1)
    keep = np.asarray(keep)
    return idx[keep], val[keep]


def extract_cycles(series: np.ndarray, gate: float = 0.0,
                   ) -> List[Tuple[float, float, float, int, int]]:
    """
    Cycles as (range, mean, count, start index, end index), count 1.0 or 0.5.

    :param gate: hysteresis gate in the series' units (0: every reversal, as the
        ``rainflow`` package counts).
    """
    idx, val = hysteresis(*reversals(series), gate)
    out = []
    stack_i: List[int] = []
    stack_x: List[float] = []
    for i, x in zip(idx.tolist(), val.tolist()):
        stack_i.append(i)
        stack_x.append(x)
        while len(stack_x) >= 3:
            x1, x2, x3 = stack_x[-3], stack_x[-2], stack_x[-1]
            big_x = abs(x3 - x2)
            big_y = abs(x2 - x1)
            if big_x < big_y:
                break
            if len(stack_x) == 3:
                out.append((big_y, 0.5 * (x1 + x2), 0.5, stack_i[0], stack_i[1]))
                del stack_x[0], stack_i[0]
            else:
                out.append((big_y, 0.5 * (x1 + x2), 1.0, stack_i[-3], stack_i[-2]))
                del stack_x[-3:-1], stack_i[-3:-1]
    for k in range(len(stack_x) - 1):
        out.append((abs(stack_x[k] - stack_x[k + 1]), 0.5 * (stack_x[k] + stack_x[k + 1]),
                    0.5, stack_i[k], stack_i[k + 1]))
    return out


def cycle_arrays(series: np.ndarray, gate: float = 0.0,
                 ) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ranges, means, counts) of the rainflow cycles, as arrays."""
    cycles = extract_cycles(series, gate)
    if not cycles:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    arr = np.asarray(cycles, dtype=float)
    return arr[:, 0], arr[:, 1], arr[:, 2]
