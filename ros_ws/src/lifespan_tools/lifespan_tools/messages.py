"""
The load history as interface messages: ``LoadSample[]`` and back, in one place.

Every float is converted explicitly: with the Jazzy wheels a field given the wrong
Python type is not caught by the setter and aborts the process when the message is sent.
"""

from typing import List, Sequence

from geometry_msgs.msg import Point, Vector3
from lifespan_interfaces.msg import LoadSample, PointLoad
from lifespan_tools.history import LoadHistory
import numpy as np


def history_to_msgs(history: LoadHistory) -> List[LoadSample]:
    """:class:`LoadHistory` -> ``LoadSample[]`` (tool frame, SI)."""
    samples = [LoadSample(time=float(t), loads=[]) for t in history.time]
    for s, p, f in zip(history.sample, history.point, history.force):
        samples[int(s)].loads.append(PointLoad(
            point=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            force=Vector3(x=float(f[0]), y=float(f[1]), z=float(f[2]))))
    return samples


def history_from_msgs(samples: Sequence[LoadSample], min_samples: int = 2) -> LoadHistory:
    """``LoadSample[]`` -> validated :class:`LoadHistory` (raises HistoryError)."""
    time = np.fromiter((s.time for s in samples), dtype=float, count=len(samples))
    rows = [(i, ld.point, ld.force) for i, s in enumerate(samples) for ld in s.loads]
    sample = np.fromiter((r[0] for r in rows), dtype=np.int64, count=len(rows))
    point = np.array([(r[1].x, r[1].y, r[1].z) for r in rows], dtype=float).reshape(-1, 3)
    force = np.array([(r[2].x, r[2].y, r[2].z) for r in rows], dtype=float).reshape(-1, 3)
    return LoadHistory.from_arrays(time, sample, point, force, min_samples=min_samples)
