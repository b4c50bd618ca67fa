"""
The exact reference of the fast path: each sample's load vector, solved.

The fast path (:mod:`rul`, :mod:`search`) must agree with :func:`direct_stress_history`;
the tests compare them.
"""

from lifespan_fea.conditioning import apply_conditioning
from lifespan_fea.tool_model import ToolModel
from lifespan_tools.history import LoadHistory
import numpy as np


def direct_stress_history(model: ToolModel, history: LoadHistory,
                          conditioned: bool = True) -> np.ndarray:
    """
    Compute stresses (3, T', E) the reference way: each sample's load vector, solved.

    The conditioning (when asked for) is applied to the stresses, one solve per raw sample:
    independent of the fast path's conditioning of the nodal loads.
    """
    fea = model.basis.model
    f = np.zeros((fea.n_dof, history.n_samples))
    for t in range(history.n_samples):
        sel = history.sample == t
        if np.any(sel):
            f[:, t] = fea.load_vector(model.mapper, history.point[sel, :2],
                                      history.force[sel, :2])
    u = fea.solve(f)
    s = fea.stresses(u).transpose(0, 2, 1)                      # (3, T, E)
    c, _ = model.conditioning(history) if conditioned else (None, None)
    return s if c is None else apply_conditioning(c, s, axis=1)
