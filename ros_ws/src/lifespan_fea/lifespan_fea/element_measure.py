"""
The per-element measure, and the fast path's narrow input.

:class:`ElementMeasure` turns nodal loads into each element's stress components and its
measure series (what rainflow counts): the response basis's table, the outline
functionals and the measure's name, nothing else of the tool model.
:class:`EpisodeLoads` is one history on one tool as the fast path needs it: the
conditioned loads, their placement on the mesh and the measure (with the material and the
damage options). :mod:`search` and :mod:`bounds` take it in place of the tool model, and
never call back into :mod:`rul`.
"""

from dataclasses import dataclass
from typing import Optional, Tuple

from lifespan_fea import measure as measures
from lifespan_fea.banded import banded_product
from lifespan_fea.damage import DamageConfig
from lifespan_fea.fea import Placement
from lifespan_fea.mesh import Mesh
from lifespan_fea.response import ResponseBasis
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import Material
import numpy as np


class ElementMeasure:
    """
    Each element's stress and measure series from nodal loads ``(W, rows)``.

    The stresses are ``W @ table[rows]`` (:class:`~lifespan_fea.response.ResponseBasis`);
    an outline element's signed measure is linear in them (``functionals``: ell, NaN
    inside), an interior one's is the critical-plane normal stress (:mod:`measure`).

    :param mesh: the tool's mesh.
    :param basis: its unit-load response basis.
    :param functionals: (E, 3) outline functionals (:func:`measure.outline_functionals`).
    :param measure: the measure's name (:data:`measure.MEASURES`).
    """

    def __init__(self, mesh: Mesh, basis: ResponseBasis, functionals: np.ndarray,
                 measure: str):
        self.mesh, self.basis, self.functionals, self.measure = mesh, basis, functionals, measure

    @property
    def n_elements(self) -> int:
        """Return the number of elements."""
        return self.mesh.n_elements

    @property
    def signed(self) -> bool:
        """Return True for a signed measure (its range up to twice its largest value)."""
        return self.measure != 'von_mises'

    def stresses_from(self, w, rows: np.ndarray, elements=None) -> np.ndarray:
        """Stress components (3, T, E') = W @ table[rows], for all or the given elements."""
        n_e = self.mesh.n_elements
        el = np.arange(n_e) if elements is None else np.asarray(elements, dtype=np.int64)
        if len(rows) == 0:
            return np.zeros((3, w.shape[0], len(el)))
        table = self.basis.table
        if elements is None:
            block = table[rows]
        else:
            block = table[np.ix_(rows, np.concatenate([el, n_e + el, 2 * n_e + el]))]
        h = banded_product(w, block)
        # Columns are [sxx | syy | sxy] per element: a view, no copy.
        return np.moveaxis(h.reshape(h.shape[0], 3, len(el)), 1, 0)

    def measure_from(self, w, rows: np.ndarray, elements: np.ndarray) -> np.ndarray:
        """
        Return the configured measure (T, E') of the given elements, from the loads W.

        Equal to ``measure_of(stresses_from(w, rows, elements), elements)``. An outline
        element's signed measure is linear in the stresses, so its table column
        (ell . the three components) is formed first: one column per element, not three.
        """
        el = np.asarray(elements, dtype=np.int64)
        ell = self.functionals[el]
        outline = ~np.isnan(ell[:, 0])
        if not self.signed or len(rows) == 0 or not outline.any():
            return self.measure_of(self.stresses_from(w, rows, el), el)
        # Outline elements first, then the interior: contiguous blocks of the result.
        order = np.argsort(~outline, kind='stable')
        n_out = int(outline.sum())
        out = np.empty((w.shape[0], len(el)))
        n, table, eo = self.mesh.n_elements, self.basis.table, el[order[:n_out]]
        g = sum(table[np.ix_(rows, k * n + eo)] * self.functionals[eo, k] for k in range(3))
        out[:, :n_out] = banded_product(w, g)
        if n_out < len(el):
            inner = el[order[n_out:]]
            out[:, n_out:] = self.measure_of(self.stresses_from(w, rows, inner), inner)
        if np.any(order != np.arange(len(el))):
            out = out[:, np.argsort(order)]
        return out

    def face_series(self, membrane, bending, elements: np.ndarray) -> np.ndarray:
        """
        Return the measure (T, 2 E') of the faces z = +t/2 (first E') and z = -t/2.

        Equal to ``measure_from`` of each face's loads (:func:`~lifespan_fea.search.faces`),
        but the membrane and the bending stress are computed once for both faces.
        """
        el = np.asarray(elements, dtype=np.int64)
        n_t, n = membrane[0].shape[0], len(el)
        out = np.empty((n_t, 2, n))
        linear = ~np.isnan(self.functionals[el, 0])
        if not self.signed:
            linear[:] = False
        if linear.any():
            eo = el[linear]
            m, b = self.measure_from(*membrane, eo), self.measure_from(*bending, eo)
            out[:, 0, linear], out[:, 1, linear] = m + b, m - b
        if not linear.all():
            inner = el[~linear]
            m, b = self.stresses_from(*membrane, inner), self.stresses_from(*bending, inner)
            out[:, 0, ~linear] = self.measure_of(m + b, inner)
            out[:, 1, ~linear] = self.measure_of(m - b, inner)
        return out.reshape(n_t, 2 * n)

    def measure_of(self, s: np.ndarray, elements=None) -> np.ndarray:
        """Return the configured measure (T, E') of stress components (3, T, E')."""
        ell = self.functionals if elements is None else self.functionals[elements]
        return measures.series(s, ell, self.measure)


@dataclass(frozen=True)
class EpisodeLoads:
    """
    One history on one tool, as the fast path (:mod:`search`, :mod:`bounds`) takes it.

    :param history: the raw contacts (forces and samples: the contact bounds read them).
    :param placed: the contacts' nodes and nodal weights on the mesh.
    :param membrane: ``(C W, rows)``: the conditioned in-plane nodal loads.
    :param bending: ``(C B, rows)``: the conditioned plate loads, or None (plane stress).
    :param measure: the per-element measure.
    :param material: the tool's material (Basquin's a and b).
    :param damage: the damage options.
    :param conditioned: the series are low-passed (then the conditioning may add up to
        twice the largest value to a series' total variation).
    """

    history: LoadHistory
    placed: Placement
    membrane: Tuple[object, np.ndarray]
    bending: Optional[Tuple[object, np.ndarray]]
    measure: ElementMeasure
    material: Material
    damage: DamageConfig
    conditioned: bool
