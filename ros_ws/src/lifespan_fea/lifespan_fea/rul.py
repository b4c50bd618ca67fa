"""
The RUL pipeline of the paper's Fig. RUL_cal, from load history to tool RUL.

Load history -> conditioning (:mod:`conditioning`: low-pass below f1 / 4, fixed grid,
zero ends) -> FEA stress history -> stress measure (:mod:`measure`: signed surface
stress) -> rainflow -> Basquin / Miner -> element RUL -> tool RUL
(eta* = min_i (1 / D_i - 1)).

Three parts: the model preparation (:mod:`tool_model`: :class:`ToolModel`, computed once
per tool and mesh), the per-element measure (:mod:`element_measure`), and here
:func:`estimate_rul`, the per-episode call: the exact maximum damage by :mod:`search`,
which computes the stress history of only the few elements whose damage bounds
(:mod:`bounds`) could hold the maximum. The history is handed over once, as an
:class:`~lifespan_fea.element_measure.EpisodeLoads`: search and bounds never call back
into the tool model. :func:`lifespan_fea.reference.direct_stress_history` is the reference
path (one solve per sample) that the fast path must agree with.
"""

from dataclasses import dataclass
from typing import Optional

from lifespan_fea.search import max_element_damage, weakest_of_map
from lifespan_fea.tool_model import CONDITIONING_KEPT, FeaConfig, MODELS, ToolModel
from lifespan_tools.history import LoadHistory
import numpy as np

__all__ = ['CONDITIONING_KEPT', 'estimate_rul', 'FeaConfig', 'MODELS', 'RulResult',
           'ToolModel']


@dataclass(frozen=True)
class RulResult:
    """
    One episode's RUL estimate.

    :param rul: tool RUL eta* (executions left); +inf when the history does no damage.
    :param max_damage: Miner damage D of the weakest element for this history.
    :param weakest_element: index of that element (-1 when nothing is damaged).
    :param weakest_point: its stress point (x, y), tool frame, m ((0, 0) if none): the
        mid-point of its outline edge, or its centroid inside the plate.
    :param element_damage: damage of every element, only when asked for (else None).
    :param n_rainflow: elements on which full rainflow ran.
    :param out_of_plane_fraction: share of force magnitude normal to the plate (dropped by
        the plane-stress model, bending in the plate model).
    """

    rul: float
    max_damage: float
    weakest_element: int
    weakest_point: tuple
    element_damage: Optional[np.ndarray]
    n_rainflow: int
    out_of_plane_fraction: float


def estimate_rul(model: ToolModel, history: LoadHistory, full_map: bool = False) -> RulResult:
    """
    RUL of the tool under one episode's load history (exact; see :mod:`damage`).

    The history goes to the model once (:meth:`ToolModel.episode_loads`, or every
    element's damage with ``full_map``) and to the search once: control comes back here
    twice.
    """
    if full_map:
        dmg = model.face_damage(history)
        found = weakest_of_map(dmg)
    else:
        dmg = None
        found = max_element_damage(model.episode_loads(history))
    point = (tuple(float(v) for v in model.stress_points[found.element])
             if found.element >= 0 else (0.0, 0.0))
    return RulResult(found.rul, found.damage, found.element, point, dmg, found.n_rainflow,
                     history.planar_fraction_dropped())
