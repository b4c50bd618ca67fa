"""Where a built-in tool is loaded decides its life: the FEA over each tool's outline."""

from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_tools.history import LoadHistory
import numpy as np
import pytest
import shapely


def _outline_push_lives(model, force_n=10.0, n=160):
    """RUL under the same inward push at points around the head's outline."""
    solid = model.tool.solid
    ring = solid.exterior
    lives = []
    for d in np.linspace(0.0, ring.length, n, endpoint=False):
        p = np.array(ring.interpolate(d).coords[0])
        q = np.array(ring.interpolate(d + 1e-4).coords[0])
        tangent = (q - p) / np.linalg.norm(q - p)
        normal = np.array([tangent[1], -tangent[0]])
        if solid.contains(shapely.Point(*(p + 1e-3 * normal))):
            normal = -normal                        # make it point outwards
        if p[1] < 0.06:                             # the head only, not the handle
            continue
        history = LoadHistory.from_arrays([0.0, 1.0], [1], [[p[0], p[1], 0.0]],
                                          [[*(-force_n * normal), 0.0]])
        lives.append(estimate_rul(model, history).rul)
    return np.array(lives)


@pytest.mark.parametrize('tool_id', ['tool1', 'tool2', 'tool3', 'tool4'])
def test_where_a_tool_is_loaded_matters(tool_id, cache_dir):
    model = ToolModel.from_id(tool_id, cache_dir=cache_dir)
    lives = _outline_push_lives(model)
    assert np.all(np.isfinite(lives)) and len(lives) > 50
    assert lives.max() / lives.min() >= 5.0
