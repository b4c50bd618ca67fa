"""
The exact maximum element damage, computing few elements' stress histories.

Elements are ranked by their :func:`~lifespan_fea.bounds.load_bounds`; the top batch is
evaluated exactly (stress history, rainflow), which gives a best damage so far. Every
element whose bound cannot beat it is skipped; when many remain, their bounds are
tightened with :func:`~lifespan_fea.bounds.interval_bounds` first. The result equals the
maximum over all elements (the bounds are never below the exact damage).

In the plate model an element's damage is that of its worse face (:func:`faces`); both
are evaluated together, and the bounds are the contact bounds' extents plus those of the
bending loads (:func:`~lifespan_fea.bounds.bending_extents`), then the interval bounds of
the worse face.
"""

import math
from typing import NamedTuple

from lifespan_fea.bounds import (bending_extents, extent_bounds, interval_bounds, load_bounds,
                                 load_extents)
from lifespan_fea.damage import max_damage, rul_from_damage
from lifespan_fea.element_measure import EpisodeLoads
import numpy as np
import scipy.sparse as sp


def faces(membrane, bending):
    """
    Return ``[(W, rows)]`` of the faces z = +t/2 and z = -t/2 from the two kinds of loads.

    Each face's stress is ``W @ table[rows]``: the in-plane columns, then the bending ones
    (negated on the face z = -t/2), so every method that takes ``(W, rows)`` serves both.
    """
    (wmat, rows), (bend, bend_rows) = membrane, bending
    both = np.concatenate([rows, bend_rows])
    if sp.issparse(wmat):
        return [(sp.hstack([wmat, sign * sp.csr_matrix(bend)]).tocsr(), both)
                for sign in (1.0, -1.0)]
    return [(np.hstack([wmat, sign * bend]), both) for sign in (1.0, -1.0)]


class Weakest(NamedTuple):
    """The search's answer: the weakest element, its damage and RUL, the work it took."""

    damage: float
    element: int
    n_rainflow: int
    #: the tool's RUL under the history, 1 / D - 1 (+inf when nothing is damaged)
    rul: float


def weakest(damage: float, element: int, n_rainflow: int) -> Weakest:
    """Return the :class:`Weakest` of an element's damage (its RUL computed)."""
    rul = float(rul_from_damage(np.array([damage]))[0]) if damage > 0 else math.inf
    return Weakest(float(damage), int(element), int(n_rainflow), rul)


def weakest_of_map(element_damage: np.ndarray) -> Weakest:
    """Return the :class:`Weakest` of every element's damage (rainflow ran on each)."""
    if not np.any(element_damage > 0):
        return weakest(0.0, -1, 0)
    worst = int(np.argmax(element_damage))
    return weakest(element_damage[worst], worst, int(np.sum(element_damage > 0)))


class _Search:
    """The best damage found so far, and the evaluation of candidate elements."""

    def __init__(self, loads: EpisodeLoads, bounds: np.ndarray):
        self.loads, self.bounds = loads, bounds
        self.best, self.element, self.n_rainflow = 0.0, -1, 0

    def evaluate(self, elements: np.ndarray) -> None:
        """Compute these elements' damage exactly (rainflow only where it could win)."""
        loads, m = self.loads, self.loads.measure
        # Outline elements first: the order :meth:`ElementMeasure.measure_from` computes in.
        elements = elements[np.argsort(np.isnan(m.functionals[elements, 0]), kind='stable')]
        if loads.bending is None:
            series = m.measure_from(*loads.membrane, elements)
        else:                       # both faces: columns [z = +t/2 | z = -t/2]
            series = m.face_series(loads.membrane, loads.bending, elements)
        d, e, visited = max_damage(series, loads.material, loads.damage, self.best)
        self.n_rainflow += visited
        if e >= 0:
            self.best, self.element = d, int(elements[e % len(elements)])

    def contenders(self, elements: np.ndarray) -> np.ndarray:
        """Return the elements whose bound still beats the best damage."""
        return elements[self.bounds[elements] > self.best]

    def tighten(self, elements: np.ndarray) -> np.ndarray:
        """Tighten these elements' bounds; return them, the most promising first."""
        tight = interval_bounds(self.loads, elements=elements)
        order = np.argsort(-tight, kind='stable')
        elements = elements[order]
        self.bounds[elements] = np.minimum(self.bounds[elements], tight[order])
        return elements


def max_element_damage(loads: EpisodeLoads, first_batch: int = 8,
                       tighten_above: int = 400) -> Weakest:
    """
    Exact (D_max, element, n_rainflow) of one history's loads on a tool.

    :param loads: the history as :meth:`lifespan_fea.tool_model.ToolModel.episode_loads`
        gives it.
    :param first_batch: elements evaluated before any pruning (the highest bounds).
    :param tighten_above: tighten the bounds (signed measures) when more elements than this
        still beat the first batch's best; the tightening costs in proportion to them.
    """
    if loads.bending is None:
        bounds = load_bounds(loads)
    else:
        hi, tv = load_extents(loads)
        hi_b, tv_b = bending_extents(loads.measure, *loads.bending)
        bounds = extent_bounds(loads, hi + hi_b, tv + tv_b)
    search = _Search(loads, bounds)
    _prune(search, first_batch, tighten_above)
    return weakest(search.best, search.element, search.n_rainflow)


def _prune(search: _Search, first_batch: int, tighten_above: int) -> None:
    """Evaluate the elements by bound, best first, until no bound beats the best damage."""
    order = np.argsort(-search.bounds, kind='stable')
    order = order[search.bounds[order] > search.best]
    if len(order):
        search.evaluate(order[:first_batch])
    rest = search.contenders(order[first_batch:])
    if len(rest) > tighten_above and search.loads.measure.signed:
        rest = search.contenders(search.tighten(rest))
        if len(rest) > first_batch:         # the most promising first: a higher best
            search.evaluate(rest[:first_batch])
            rest = search.contenders(rest[first_batch:])
    if len(rest):
        search.evaluate(rest)
