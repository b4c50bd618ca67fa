"""The load-history type: joining, window averages, messages, and atomic writes."""

import json
import math
import time

from lifespan_tools.atomic import atomic_write
from lifespan_tools.guard import call, CallbackGuard
from lifespan_tools.history import HistoryError, LoadHistory
from lifespan_tools.messages import history_from_msgs, history_to_msgs
import numpy as np
import pytest


def _history(rng, n=12, t0=0.0, dt=0.01):
    counts = rng.integers(0, 3, n)
    sample = np.repeat(np.arange(n), counts)
    return LoadHistory.from_arrays(t0 + dt * np.arange(1, n + 1), sample,
                                   rng.normal(size=(len(sample), 3)),
                                   rng.normal(size=(len(sample), 3)), min_samples=0)


@pytest.fixture
def rng():
    return np.random.default_rng(3)


def test_concat_keeps_every_contact_with_its_sample(rng):
    a, b = _history(rng), _history(rng, t0=0.12)
    joined = LoadHistory.concat([a, b])
    assert joined.n_samples == a.n_samples + b.n_samples
    for i in range(b.n_samples):
        for got, want in zip(joined.loads_of(a.n_samples + i), b.loads_of(i)):
            assert np.array_equal(got, want)
    assert LoadHistory.concat([]).n_samples == 0
    with pytest.raises(HistoryError, match='backwards'):
        LoadHistory.concat([b, a])


def test_window_average_worked_by_hand():
    # Substeps at 0.1, 0.2, 0.3, 0.4 s; windows of 0.2 s from the first: {0.1, 0.2},
    # {0.3, 0.4}. Forces are divided by the window's two substeps, stamped at its end.
    h = LoadHistory.from_arrays([0.1, 0.2, 0.3, 0.4], [0, 1, 1, 3],
                                [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]],
                                [[2, 0, 0], [4, 0, 0], [6, 0, 0], [8, 0, 0]])
    w = h.window_average(0.2)
    assert w.time.tolist() == [0.2, 0.4]
    assert w.sample.tolist() == [0, 0, 0, 1]
    assert w.point[:, 0].tolist() == [0, 1, 2, 3]
    assert w.force[:, 0].tolist() == [1, 2, 3, 4]
    assert w.window_average(0.0) is w


def test_messages_round_trip_exactly(rng):
    h = _history(rng)
    msgs = history_to_msgs(h)
    assert len(msgs) == h.n_samples
    assert all(isinstance(s.loads[0].force.x, float) for s in msgs if s.loads)
    assert history_from_msgs(msgs, min_samples=0) == h
    with pytest.raises(HistoryError, match='at least 2'):
        history_from_msgs(msgs[:1])
    msgs[2].time = math.nan
    with pytest.raises(HistoryError, match='NaN'):
        history_from_msgs(msgs)


def test_atomic_write_bytes_text_and_writer(tmp_path):
    target = tmp_path / 'sub' / 'f.json'
    atomic_write(target, json.dumps({'a': 1}))
    assert json.loads(target.read_text()) == {'a': 1}
    atomic_write(target, b'xyz')
    assert target.read_bytes() == b'xyz'
    atomic_write(target, lambda fh: fh.write(b'from a writer'))
    assert target.read_bytes() == b'from a writer'

    def failing(fh):
        fh.write(b'half')
        raise RuntimeError('writer died')
    with pytest.raises(RuntimeError):
        atomic_write(target, failing)
    assert target.read_bytes() == b'from a writer'        # the old file is intact
    assert [p.name for p in target.parent.iterdir()] == ['f.json']   # no temp file left


class _Log:
    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(text)


class _Reply:
    success = True
    message = ''


def test_guard_answers_failure_and_logs_the_traceback_once():
    log = _Log()
    guard = CallbackGuard(log)

    def on_request(request, response):
        raise KeyError(request)
    guarded = guard.service(on_request)
    for i in range(3):
        reply = guarded('r%d' % i, _Reply())
        assert not reply.success and 'KeyError' in reply.message and 'on_request' in reply.message
    assert len(log.lines) == 3 and 'Traceback' in log.lines[0]
    assert all('Traceback' not in line for line in log.lines[1:])

    class Result:
        def __init__(self, successful, reason):
            self.successful, self.reason = successful, reason
    result = guard.parameters(lambda params: 1 / 0, Result)([])
    assert not result.successful and 'ZeroDivisionError' in result.reason
    seen = []
    assert guard.action(lambda: [][1], seen.append)() is None
    assert seen and 'IndexError' in seen[0]
    assert guard.failures == 5


class _Context:
    def __init__(self, up: bool):
        self.up = up

    def ok(self):
        return self.up


class _SilentClient:
    """A client whose replies never come."""

    srv_name = '/nobody'

    def __init__(self, up: bool = True):
        self.context = _Context(up)
        self.removed = False

    def call_async(self, request):
        class Future:
            def add_done_callback(self, fn):
                pass
        return Future()

    def remove_pending_request(self, future):
        self.removed = True


def test_call_times_out_with_the_service_name():
    client = _SilentClient()
    with pytest.raises(TimeoutError, match='/nobody within'):
        call(client, object(), timeout_s=0.01)
    assert client.removed


def test_call_ends_at_once_when_its_context_is_shut_down():
    client = _SilentClient(up=False)
    t0 = time.monotonic()
    with pytest.raises(TimeoutError, match='/nobody: shut down'):
        call(client, object(), timeout_s=60.0)
    assert time.monotonic() - t0 < 5.0
    assert client.removed
