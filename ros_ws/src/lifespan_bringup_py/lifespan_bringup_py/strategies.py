"""
The scripted strategies' tool lives: the simulator's episodes evaluated by the FEA.

This is where the robot side (:mod:`lifespan_sim.scripted`) and the FEA meet in-process,
for the strategy tables of the sim README, the figure scripts and their tests.
"""

from typing import Dict, Sequence, Tuple

from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_sim.scripted import DOOR_STRATEGIES, front_face, push_at_offset, run_actions

#: Object-Moving's three front-face contacts, as fractions of the face's half-width.
OFFSET_FRACTIONS = (-0.7, 0.0, 0.7)


def face_offsets(tool, fractions: Sequence[float] = OFFSET_FRACTIONS) -> Dict[float, float]:
    """Return ``{fraction: offset_m}``: contact places on the front face (tool x, m)."""
    lo, hi = front_face(tool)
    centre, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return {f: centre + f * half for f in fractions}


def compare_offsets(env, model: ToolModel, fractions: Sequence[float] = OFFSET_FRACTIONS,
                    seed: int = 0) -> Dict[float, Tuple[bool, int, float]]:
    """
    RUL of front-face pushes at fractions of the face's half-width from its centre.

    Returns ``{offset_m: (success, steps, rul)}``.
    """
    out = {}
    for u in face_offsets(model.tool, fractions).values():
        run = push_at_offset(env, u, seed)
        out[u] = (run['success'], run['steps'], estimate_rul(model, run['history']).rul)
    return out


def compare_door_strategies(env, model: ToolModel, strategies=None,
                            seed: int = 0) -> Dict[str, Tuple[bool, int, float]]:
    """
    RUL of the Door-Opening strategies (default :data:`DOOR_STRATEGIES`).

    Returns ``{name: (success, steps, rul)}``.
    """
    out = {}
    for name, actions in (strategies or DOOR_STRATEGIES).items():
        run = run_actions(env, actions, seed)
        out[name] = (run['success'], run['steps'], estimate_rul(model, run['history']).rul)
    return out
