"""
Episode load histories: the input of the FEA, validated, with ``.npz`` and JSON files.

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


@dataclass(frozen=True)
class LoadHistory:
    """A validated load history (see the module docstring)."""

    time: np.ndarray
    sample: np.ndarray
    point: np.ndarray
    force: np.ndarray

    @property
    def n_samples(self) -> int:
        """Return the number of load samples T."""
        return int(len(self.time))

    @classmethod
    def from_arrays(cls, time: Any, sample: Any, point: Any, force: Any) -> 'LoadHistory':
        """Validate and build; raises :class:`HistoryError` with the reason."""
        t = np.asarray(time, dtype=float).reshape(-1)
        s = np.asarray(sample).reshape(-1)
        p = _as_xyz(point, 'point')
        f = _as_xyz(force, 'force')
        if len(t) < 2:
            raise HistoryError('the history has %d sample(s); at least 2 are needed for a '
                               'stress cycle' % len(t))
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
            samples = doc['samples'] if isinstance(doc, dict) else doc
            return LoadHistory.from_samples(
                (s['time'], [(ld['point'], ld['force']) for ld in s.get('loads', [])])
                for s in samples)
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
