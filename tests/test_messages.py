"""The two wire forms of a load history: flat arrays and ``LoadSample[]`` say the same."""

from lifespan_interfaces.srv import EstimateRul, StepEpisode
from lifespan_tools.history import HistoryError, LoadHistory
from lifespan_tools.messages import get_history, history_from_msgs, set_history
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message


def _history(rng, n=60):
    """``n`` samples, 0-3 contacts each, some samples with none."""
    counts = rng.integers(0, 4, size=n)
    sample = np.repeat(np.arange(n), counts)
    return LoadHistory.from_arrays(np.cumsum(rng.uniform(1e-3, 5e-3, n)), sample,
                                   rng.normal(size=(len(sample), 3)),
                                   rng.normal(scale=30.0, size=(len(sample), 3)))


def _same(a, b):
    for field in ('time', 'sample', 'point', 'force'):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_flat_and_nested_forms_carry_the_same_history_through_serialisation(seed):
    history = _history(np.random.default_rng(seed))
    request = EstimateRul.Request(tool='tool1')
    set_history(request, 'history', history, nested=True)
    wire = deserialize_message(serialize_message(request), EstimateRul.Request)
    _same(get_history(wire, 'history'), history)                 # flat, bit for bit
    _same(history_from_msgs(wire.history), history)               # nested, bit for bit
    flat_only = EstimateRul.Request(tool='tool1')
    set_history(flat_only, 'history', history, nested=False)
    assert len(flat_only.history) == 0
    _same(get_history(deserialize_message(serialize_message(flat_only),
                                          EstimateRul.Request), 'history'), history)


def test_without_the_flat_form_the_nested_one_is_read():
    history = _history(np.random.default_rng(3), n=5)
    response = StepEpisode.Response()
    set_history(response, 'loads', history)
    response.loads_time = []            # an older sender: LoadSample[] only
    _same(get_history(response, 'loads', min_samples=0), history)
    assert get_history(StepEpisode.Response(), 'loads', min_samples=0).n_samples == 0


def test_flat_form_errors_name_the_problem():
    history = _history(np.random.default_rng(4), n=6)
    request = EstimateRul.Request()
    set_history(request, 'history', history, nested=False)
    short = EstimateRul.Request(history_time=request.history_time,
                                history_sample=request.history_sample,
                                history_point_force=request.history_point_force[:-1])
    with pytest.raises(HistoryError, match='6 per contact'):
        get_history(short, 'history')
    bad = EstimateRul.Request(history_time=request.history_time,
                              history_sample=[0, 99], history_point_force=[0.0] * 12)
    with pytest.raises(HistoryError, match='sample indices'):
        get_history(bad, 'history')
    nan = EstimateRul.Request(history_time=request.history_time,
                              history_sample=[0], history_point_force=[0.0] * 5 + [np.nan])
    with pytest.raises(HistoryError, match='NaN'):
        get_history(nan, 'history')
    back = EstimateRul.Request(history_time=[0.0, 1.0, 0.5])
    with pytest.raises(HistoryError, match='backwards'):
        get_history(back, 'history')
