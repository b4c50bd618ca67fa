"""
Episode load histories: the one form of a tool's contact loads, validated, with files.

The simulator records a step's loads as a history, the step reply and the topics carry
them as ``LoadSample[]`` (:mod:`lifespan_tools.messages` converts), and the FEA evaluates
them.

In memory a history is flat arrays (one row per contact), which is what the FEA needs:

- ``time`` (T,): seconds since the episode started, non-decreasing;
- ``sample`` (L,): the sample (0..T-1) each contact belongs to;
- ``point`` (L, 3): contact point on the tool, tool frame, m;
- ``force`` (L, 3): force applied to the tool at that point, tool frame, N.

File formats (``lifespan-fea estimate TOOL HISTORY``):

- ``.npz`` with exactly those four arrays (``point``/``force`` may be (L, 2));
- ``.json``: ``{"samples": [{"time": 0.0, "loads": [{"point": [x, y, z],
  "force": [fx, fy, fz]}, ...]}, ...]}``, the same shape as ``LoadSample[]``.

The FEA is plane stress in the tool's x-y plane: z components of points and forces are
dropped (a force normal to the plate is not carried by a plane-stress model), and the
fraction of force magnitude dropped is reported with each estimate.
"""

from dataclasses import dataclass
import json
import pathlib
from typing import Any, Iterable, Sequence, Tuple

import numpy as np


Contact = Tuple[Sequence[float], Sequence[float]]


class HistoryError(ValueError):
    """A load history that cannot be evaluated, with the reason."""


@dataclass(frozen=True, eq=False)
class LoadHistory:
    """A validated load history (see the module docstring); equal if all arrays are."""

    time: np.ndarray
    sample: np.ndarray
    point: np.ndarray
    force: np.ndarray

    def __eq__(self, other) -> bool:
        if not isinstance(other, LoadHistory):
            return NotImplemented
        return all(np.array_equal(getattr(self, k), getattr(other, k))
                   for k in ('time', 'sample', 'point', 'force'))

    __hash__ = None

    @property
    def n_samples(self) -> int:
        """Return the number of load samples T."""
        return int(len(self.time))

    @classmethod
    def from_arrays(cls, time: Any, sample: Any, point: Any, force: Any,
                    min_samples: int = 2) -> 'LoadHistory':
        """
        Validate and build; raises :class:`HistoryError` with the reason.

        :param min_samples: fewest samples accepted. The FEA needs 2 (a stress cycle); a
            simulator step's part of an episode may have fewer.
        """
        t = np.asarray(time, dtype=float).reshape(-1)
        s = np.asarray(sample).reshape(-1)
        p = _as_xyz(point, 'point')
        f = _as_xyz(force, 'force')
        if len(t) < min_samples:
            raise HistoryError('the history has %d sample(s); at least %d are needed%s'
                               % (len(t), min_samples,
                                  ' for a stress cycle' if min_samples == 2 else ''))
        if not np.all(np.isfinite(t)):
            raise HistoryError('time contains NaN or Inf')
        back = np.nonzero(np.diff(t) < 0)[0]
        if len(back):
            i = int(back[0])
            raise HistoryError('time goes backwards at sample %d (%.9g s after %.9g s)'
                               % (i + 1, t[i + 1], t[i]))
        if not (len(s) == len(p) == len(f)):
            raise HistoryError('sample, point and force must have one row per contact')
        if len(s) and (s.dtype.kind not in 'iu' or s.min() < 0 or s.max() >= len(t)):
            raise HistoryError('sample indices must be integers in [0, %d)' % len(t))
        if not np.all(np.isfinite(p)):
            raise HistoryError('a contact point contains NaN or Inf')
        if not np.all(np.isfinite(f)):
            raise HistoryError('a contact force contains NaN or Inf')
        return cls(t, s.astype(np.int64), p, f)

    @classmethod
    def from_samples(cls, samples: Iterable[Tuple[float, Sequence[Contact]]]) -> 'LoadHistory':
        """Build from ``[(time, [(point, force), ...]), ...]``."""
        time, sample, point, force = [], [], [], []
        for i, (t, loads) in enumerate(samples):
            time.append(t)
            for p, f in loads:
                sample.append(i)
                point.append(list(p))
                force.append(list(f))
        return cls.from_arrays(time, np.asarray(sample, dtype=np.int64),
                               np.asarray(point, dtype=float).reshape(-1, _width(point)),
                               np.asarray(force, dtype=float).reshape(-1, _width(force)))

    @classmethod
    def empty(cls) -> 'LoadHistory':
        """Return a history with no samples."""
        return cls(np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros((0, 3)), np.zeros((0, 3)))

    @classmethod
    def concat(cls, parts: Sequence['LoadHistory']) -> 'LoadHistory':
        """Join histories in order (e.g. an episode's steps); time must not go back."""
        parts = list(parts)
        if not parts:
            return cls.empty()
        offsets = np.cumsum([0] + [p.n_samples for p in parts[:-1]])
        return cls.from_arrays(
            np.concatenate([p.time for p in parts]),
            np.concatenate([p.sample + o for p, o in zip(parts, offsets)]).astype(np.int64),
            np.vstack([p.point for p in parts]), np.vstack([p.force for p in parts]),
            min_samples=0)

    def loads_of(self, i: int) -> Tuple[np.ndarray, np.ndarray]:
        """Return the (points, forces) rows of sample ``i``, each (k, 3)."""
        rows = self.sample == i
        return self.point[rows], self.force[rows]

    def window_average(self, window_s: float) -> 'LoadHistory':
        """
        Average the loads over consecutive windows of ``window_s`` (box filter).

        Each window becomes one sample that holds every contact of its samples with the
        forces divided by the number of samples, stamped with the window's last time. The
        FEA is linear in the loads, so the stress of a window's sample is exactly the mean
        stress over its samples: the stress history is box-filtered and decimated. Windows
        are counted from the first sample; ``window_s`` <= 0 returns the history unchanged.
        """
        if window_s <= 0.0 or self.n_samples == 0:
            return self
        window = np.floor((self.time - self.time[0]) / window_s + 1e-9).astype(np.int64)
        # Consecutive samples of the same window form one group.
        starts = np.concatenate([[True], window[1:] != window[:-1]])
        group = np.cumsum(starts) - 1
        size = np.bincount(group)
        last = np.concatenate([np.nonzero(starts)[0][1:], [self.n_samples]]) - 1
        row_group = group[self.sample]
        order = np.argsort(row_group, kind='stable')
        return LoadHistory.from_arrays(
            self.time[last], row_group[order], self.point[order],
            self.force[order] / size[row_group[order], None], min_samples=0)

    def planar_fraction_dropped(self) -> float:
        """Share of the total force magnitude that lies out of the plate's plane (z)."""
        total = float(np.linalg.norm(self.force, axis=1).sum())
        if total == 0.0:
            return 0.0
        return float(np.abs(self.force[:, 2]).sum()) / total


def _width(rows: list) -> int:
    return len(rows[0]) if rows else 3


def _as_xyz(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise HistoryError('%s must be numbers: %s' % (name, exc)) from exc
    if arr.size == 0:
        return np.zeros((0, 3))
    if arr.ndim != 2 or arr.shape[1] not in (2, 3):
        raise HistoryError('%s must have shape (L, 2) or (L, 3), got %s' % (name, arr.shape))
    if arr.shape[1] == 2:
        arr = np.column_stack([arr, np.zeros(len(arr))])
    return arr


def _json_samples(samples: list, path: pathlib.Path):
    """Yield (time, [(point, force)]) of a JSON history's samples; HistoryError if malformed."""
    for i, s in enumerate(samples):
        if not isinstance(s, dict) or 'time' not in s:
            raise HistoryError('%s: sample %d has no "time"' % (path, i))
        loads = s.get('loads', [])
        if not isinstance(loads, list) or not all(
                isinstance(ld, dict) and 'point' in ld and 'force' in ld for ld in loads):
            raise HistoryError('%s: sample %d: "loads" must be a list of {"point", "force"}'
                               % (path, i))
        yield s['time'], [(ld['point'], ld['force']) for ld in loads]


def load_history(path: pathlib.Path) -> LoadHistory:
    """Read a ``.npz`` or ``.json`` history file (formats in the module docstring)."""
    path = pathlib.Path(path)
    try:
        if path.suffix == '.npz':
            with np.load(path, allow_pickle=False) as data:
                missing = {'time', 'sample', 'point', 'force'} - set(data.files)
                if missing:
                    raise HistoryError('%s: missing arrays %s' % (path, sorted(missing)))
                return LoadHistory.from_arrays(data['time'], data['sample'], data['point'],
                                               data['force'])
        if path.suffix == '.json':
            doc = json.loads(path.read_text())
            samples = doc.get('samples') if isinstance(doc, dict) else doc
            if not isinstance(samples, list):
                raise HistoryError('%s: no list of samples (expected {"samples": [{"time": '
                                   't, "loads": [{"point": [x, y], "force": [fx, fy]}]}]} '
                                   'or the list itself)' % path)
            return LoadHistory.from_samples(_json_samples(samples, path))
    except HistoryError:
        raise
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise HistoryError('%s: cannot read the history: %s' % (path, exc)) from exc
    raise HistoryError('%s: unknown history format (use .npz or .json)' % path)


def save_history(history: LoadHistory, path: pathlib.Path) -> None:
    """Write a history as ``.npz`` or ``.json`` (by suffix)."""
    path = pathlib.Path(path)
    if path.suffix == '.npz':
        np.savez(path, time=history.time, sample=history.sample, point=history.point,
                 force=history.force)
        return
    samples = [{'time': float(t), 'loads': []} for t in history.time]
    for s, p, f in zip(history.sample, history.point, history.force):
        samples[int(s)]['loads'].append({'point': p.tolist(), 'force': f.tolist()})
    path.write_text(json.dumps({'samples': samples}))
