"""
The RUL with the loads normal to the plate: membrane and bending together (reference path).

The plane-stress pipeline (:mod:`rul`) drops each contact's force component normal to
the plate. Here that component, and the moment of the in-plane force about the
mid-plane (the contact sits on a face edge, at height z), load the Kirchhoff plate
(:mod:`plate`) on the same mesh. A force (F_x, F_y, F_z) at (x, y, z) does the work
F_z w - z (F_x dw/dx + F_y dw/dy) on the plate's deflection w (the fibre through the point
turns with the slopes), which gives its load vector. The loads are conditioned as the
in-plane ones are (the same matrix: the models are linear), each conditioned sample is
solved, and the surface stress of each face is the membrane stress plus or minus the
bending stress. The signed measure (outline tangent, critical plane inside) runs on both
faces; an element's damage is that of its worse face.

This is the exact reference: a solve per conditioned sample and rainflow on every
element (about a second per episode), for comparing the models, independent of the
response table; the estimate's ``plate`` model (:mod:`rul`, :mod:`search`) must agree
with it.
"""

from typing import NamedTuple

from lifespan_fea import measure as measures
from lifespan_fea.conditioning import apply_conditioning
from lifespan_fea.damage import all_damage
from lifespan_fea.plate import PlateModel
from lifespan_tools.history import LoadHistory
import numpy as np


class BendingResult(NamedTuple):
    """Damage with and without bending, element by element."""

    #: (E,) damage of the plane-stress model alone (the normal loads dropped).
    membrane: np.ndarray
    #: (E,) damage of the worse face with membrane and bending stress.
    combined: np.ndarray

    @property
    def rul_membrane(self) -> float:
        """Return the tool RUL of the plane-stress model."""
        return _rul(self.membrane)

    @property
    def rul_combined(self) -> float:
        """Return the tool RUL with bending."""
        return _rul(self.combined)


def _rul(damage: np.ndarray) -> float:
    d = float(damage.max()) if len(damage) else 0.0
    return 1.0 / d - 1.0 if d > 0 else float('inf')


def plate_load_matrix(plate: PlateModel, history: LoadHistory) -> np.ndarray:
    """Return the plate load vectors (T, n_dof) of a history's normal forces and offsets."""
    out = np.zeros((history.n_samples, plate.n_dof))
    if len(history.sample) == 0:
        return out
    pts = history.point[:, :2]
    element = plate.containing_elements(pts)
    value, grad_x, grad_y = plate.shape_functions(element, pts)
    f, z = history.force, history.point[:, 2]
    load = (value * f[:, 2:3] - z[:, None] * (grad_x * f[:, 0:1] + grad_y * f[:, 1:2]))
    rows = np.repeat(history.sample, 6)
    cols = plate.mesh.elements[element].reshape(-1)
    np.add.at(out, (rows, cols), load.reshape(-1))
    return out


def bending_stress_history(model, plate: PlateModel, history: LoadHistory) -> np.ndarray:
    """Return the bending stress (3, T', E) at the face z = +t/2, on the conditioned grid."""
    loads = plate_load_matrix(plate, history)                           # (T, n_dof)
    c, _ = model.conditioning(history)
    if c is not None:
        loads = apply_conditioning(c, loads)
    u = plate.solve(loads.T)                                            # (n_dof, T')
    return plate.surface_stress(u).transpose(2, 1, 0)                   # (3, T', E)


def damage_with_bending(model, history: LoadHistory, plate: PlateModel = None
                        ) -> BendingResult:
    """Return every element's damage without and with the loads normal to the plate."""
    if plate is None:
        plate = PlateModel(model.mesh, model.tool.material)
    material, cfg = model.tool.material, model.config.damage
    membrane = model.stress_history(history)                            # (3, T', E)
    bending = bending_stress_history(model, plate, history)
    faces = []
    for sign in (1.0, -1.0):
        series = measures.series(membrane + sign * bending, model.functionals,
                                 model.config.measure)
        faces.append(all_damage(series, material, cfg))
    only_membrane = all_damage(model.element_measure.measure_of(membrane), material, cfg)
    return BendingResult(only_membrane, np.maximum(faces[0], faces[1]))
