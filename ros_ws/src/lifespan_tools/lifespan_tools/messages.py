"""
The load history as interface messages, in one place: ``LoadSample[]`` and the flat form.

A history travels in two forms (both in the contract): the nested ``LoadSample[]`` field
(e.g. ``history``) and three flat arrays beside it, ``<field>_time`` (float64, one per
sample), ``<field>_sample`` (int32, one per contact) and ``<field>_point_force`` (float64,
six per contact: point x y z, force x y z). The flat form is used when ``<field>_time`` is
non-empty. It costs a copy per array instead of four message objects per contact: a
step reply of ~60 samples took 4.2-4.7 ms to convert, serialise and deserialise nested.

Every float is converted explicitly: with the Jazzy wheels a field given the wrong
Python type is not caught by the setter and aborts the process when the message is sent.
"""

import array
from typing import List, Sequence

from geometry_msgs.msg import Point, PoseStamped, Vector3
from lifespan_interfaces.msg import LoadSample, PointLoad
from lifespan_tools.history import HistoryError, LoadHistory
import numpy as np
from sensor_msgs.msg import JointState

#: a task's state kind (lifespan_sim.tasks.TaskState) -> its message type
STATE_TYPES = {'pose': PoseStamped, 'joints': JointState}


def state_message(kind: str, names: Sequence[str], values: Sequence[float],
                  frame_id: str, stamp=None):
    """
    Return a task's state message, by ``kind`` (:data:`STATE_TYPES`).

    ``pose``: a PoseStamped at ``values`` = (x, y, z) with the identity orientation;
    ``joints``: a JointState of ``names`` at ``values``.
    """
    if kind == 'pose':
        x, y, z = (float(v) for v in values)
        msg = PoseStamped()
        msg.pose.position = Point(x=x, y=y, z=z)
        msg.pose.orientation.w = 1.0
    else:
        msg = JointState(name=list(names), position=[float(v) for v in values])
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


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


def _doubles(values) -> array.array:
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(values, dtype='=f8').tobytes())
    return out


def set_history(msg, field: str, history: LoadHistory, nested: bool = True) -> None:
    """
    Write ``history`` into ``msg``'s ``<field>`` forms.

    The flat ``<field>_*`` arrays always; ``<field>`` (``LoadSample[]``) too when ``nested``.
    """
    if history.sample.size and history.sample.max() >= 2 ** 31:
        raise HistoryError('too many samples for the int32 sample index')
    setattr(msg, field + '_time', _doubles(history.time))
    index = array.array('i')
    index.frombytes(np.ascontiguousarray(history.sample, dtype='=i4').tobytes())
    setattr(msg, field + '_sample', index)
    setattr(msg, field + '_point_force',
            _doubles(np.hstack([history.point, history.force]).reshape(-1)))
    if nested:
        setattr(msg, field, history_to_msgs(history))


def get_history(msg, field: str, min_samples: int = 2) -> LoadHistory:
    """
    Read ``msg``'s ``<field>`` history (raises HistoryError with the reason).

    The flat ``<field>_*`` arrays when ``<field>_time`` is non-empty, else ``<field>``
    (``LoadSample[]``).
    """
    time = getattr(msg, field + '_time')
    if not len(time):
        return history_from_msgs(getattr(msg, field), min_samples=min_samples)
    sample = np.asarray(getattr(msg, field + '_sample'), dtype=np.int64)
    rows = np.asarray(getattr(msg, field + '_point_force'), dtype=float)
    if rows.size != 6 * sample.size:
        raise HistoryError('%s_point_force has %d values; 6 per contact (%d contacts in '
                           '%s_sample) are needed' % (field, rows.size, sample.size, field))
    rows = rows.reshape(-1, 6)
    return LoadHistory.from_arrays(np.asarray(time, dtype=float), sample, rows[:, :3],
                                   rows[:, 3:], min_samples=min_samples)
