"""
The safety envelope: every Cartesian command is checked before it is sent.

It is stricter than, and never a replacement for, the robot's own safety configuration
(the UR controller's safety limits, set on the teach pendant and protected by its safety
password). It rejects a command whose target is not finite, lies outside a workspace box,
or asks for a TCP speed above ``max_tcp_speed_m_s`` (default 0.25 m/s), a rotation above
``max_rotation_rad`` per command or a turning rate above ``max_tcp_turn_rad_s``, or whose
orientation leaves the orientation envelope: tilted by more than ``max_tilt_rad`` or
turned about the tool axis by more than ``max_yaw_rad`` from the reference orientation
(the task's ready pose, :meth:`SafetyEnvelope.around`; the per-command limit alone let
seven 0.45 rad steps in one direction turn the flange upwards). A measured TCP force above
``max_tcp_force_n`` stops the arm. The limits come from a YAML file
(``config/safety_envelope.yaml``).
"""

from dataclasses import dataclass, fields, replace
import math
import pathlib
from typing import Optional, Sequence, Tuple

from lifespan_tools.yaml_io import yaml_problem
import numpy as np
import yaml


def shipped_envelope() -> pathlib.Path:
    """Return ``config/safety_envelope.yaml``: the installed one, else the source tree's."""
    here = pathlib.Path(__file__).resolve()
    # <prefix>/lib/pythonX.Y/site-packages/lifespan_sim/hardware/envelope.py
    installed = here.parents[5] / 'share' / 'lifespan_sim' / 'config' / 'safety_envelope.yaml'
    return installed if installed.exists() else here.parents[2] / 'config' / \
        'safety_envelope.yaml'


class EnvelopeError(ValueError):
    """A command or reading outside the safety envelope (the reason is the message)."""


@dataclass(frozen=True)
class SafetyEnvelope:
    """
    Limits of what the hardware path sends (base frame, SI units).

    :param workspace_low_m: lower corner of the TCP box (x, y, z).
    :param workspace_high_m: upper corner.
    :param max_tcp_speed_m_s: largest mean TCP speed of one move (distance / duration).
    :param max_rotation_rad: largest rotation of the TCP in one command.
    :param max_tcp_force_n: a measured TCP force above this stops the arm.
    :param min_move_duration_s: shortest duration a move may be given.
    :param max_tcp_turn_rad_s: largest mean turning rate of one move (rotation / duration).
    :param max_tilt_rad: largest angle between the tool axis (TCP z) and the reference's.
    :param max_yaw_rad: largest turn about the tool axis from the reference.
    :param reference_rotvec: the reference orientation (rotation vector, base frame);
        None: no orientation envelope until :meth:`around` sets one.
    """

    workspace_low_m: Tuple[float, float, float] = (0.10, -0.40, 0.02)
    workspace_high_m: Tuple[float, float, float] = (0.80, 0.40, 0.80)
    max_tcp_speed_m_s: float = 0.25
    max_rotation_rad: float = 0.5
    max_tcp_force_n: float = 80.0
    min_move_duration_s: float = 0.05
    max_tcp_turn_rad_s: float = 1.5
    max_tilt_rad: float = 0.35
    max_yaw_rad: float = 1.0
    reference_rotvec: Optional[Tuple[float, float, float]] = None

    def __post_init__(self):
        lo, hi = np.asarray(self.workspace_low_m, float), np.asarray(self.workspace_high_m, float)
        if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo)) \
                or not np.all(np.isfinite(hi)) or np.any(lo >= hi):
            raise ValueError('workspace_low_m and workspace_high_m must be finite 3-vectors '
                             'with low < high, got %s and %s' % (lo.tolist(), hi.tolist()))
        for name in ('max_tcp_speed_m_s', 'max_rotation_rad', 'max_tcp_force_n',
                     'min_move_duration_s', 'max_tcp_turn_rad_s', 'max_tilt_rad',
                     'max_yaw_rad'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError('%s must be a finite number > 0, got %r' % (name, v))
        if self.max_tcp_speed_m_s > 1.0:
            raise ValueError('max_tcp_speed_m_s above 1 m/s is not a safety envelope')
        if self.max_tilt_rad > math.pi / 2 or self.max_yaw_rad > math.pi:
            raise ValueError('max_tilt_rad above pi/2 or max_yaw_rad above pi is not a '
                             'safety envelope')
        if self.reference_rotvec is not None:
            ref = np.asarray(self.reference_rotvec, dtype=float)
            if ref.shape != (3,) or not np.all(np.isfinite(ref)):
                raise ValueError('reference_rotvec must be 3 finite numbers, got %r'
                                 % (self.reference_rotvec,))

    def around(self, rotvec: Sequence[float]) -> 'SafetyEnvelope':
        """Return this envelope with its orientation envelope around ``rotvec``."""
        return replace(self, reference_rotvec=tuple(float(v) for v in rotvec))

    @classmethod
    def from_yaml(cls, path) -> 'SafetyEnvelope':
        """Read the limits from a YAML mapping of these field names (unknown keys refused)."""
        try:
            data = yaml.safe_load(pathlib.Path(path).read_text()) or {}
        except yaml.YAMLError as exc:
            raise ValueError('%s: %s' % (path, yaml_problem(exc))) from exc
        if not isinstance(data, dict):
            raise ValueError('%s: the safety envelope must be a mapping' % path)
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ValueError('%s: unknown safety envelope keys %s (known: %s)'
                             % (path, unknown, sorted(known)))
        kw = {k: tuple(float(x) for x in v) if isinstance(v, list) else
              (None if v is None else float(v)) for k, v in data.items()}
        return cls(**kw)

    def check_move(self, current: Sequence[float], target: Sequence[float],
                   duration_s: float) -> None:
        """
        Raise EnvelopeError unless a move from ``current`` to ``target`` is allowed.

        Poses are (x, y, z, rx, ry, rz), a position and a rotation vector (ur_rtde's form).
        """
        c, t = np.asarray(current, dtype=float), np.asarray(target, dtype=float)
        if c.shape != (6,) or t.shape != (6,):
            raise EnvelopeError('poses must have 6 values (x, y, z, rx, ry, rz)')
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(c))):
            raise EnvelopeError('a pose is not finite (NaN or Inf): nothing sent')
        d = float(duration_s)
        if not math.isfinite(d) or d < self.min_move_duration_s:
            raise EnvelopeError('move duration %r s is below %g s'
                                % (duration_s, self.min_move_duration_s))
        lo, hi = np.asarray(self.workspace_low_m), np.asarray(self.workspace_high_m)
        if np.any(t[:3] < lo) or np.any(t[:3] > hi):
            raise EnvelopeError('target %s m is outside the workspace box %s..%s'
                                % (np.round(t[:3], 4).tolist(), lo.tolist(), hi.tolist()))
        speed = float(np.linalg.norm(t[:3] - c[:3])) / d
        if speed > self.max_tcp_speed_m_s:
            raise EnvelopeError('move at %.3f m/s exceeds max_tcp_speed_m_s %.3f'
                                % (speed, self.max_tcp_speed_m_s))
        turn = rotation_angle(c[3:], t[3:])
        if turn > self.max_rotation_rad:
            raise EnvelopeError('rotation of %.3f rad exceeds max_rotation_rad %.3f'
                                % (turn, self.max_rotation_rad))
        if turn / d > self.max_tcp_turn_rad_s:
            raise EnvelopeError('turn at %.3f rad/s exceeds max_tcp_turn_rad_s %.3f'
                                % (turn / d, self.max_tcp_turn_rad_s))
        self.check_orientation(t[3:])

    def check_orientation(self, rotvec: Sequence[float]) -> None:
        """Raise EnvelopeError if ``rotvec`` lies outside the orientation envelope."""
        if self.reference_rotvec is None:
            return
        tilt, yaw = tilt_and_yaw(self.reference_rotvec, rotvec)
        if tilt > self.max_tilt_rad:
            raise EnvelopeError('the tool axis would tilt %.3f rad from the ready pose '
                                '(max_tilt_rad %.3f)' % (tilt, self.max_tilt_rad))
        if abs(yaw) > self.max_yaw_rad:
            raise EnvelopeError('the tool would turn %.3f rad about its axis from the ready '
                                'pose (max_yaw_rad %.3f)' % (yaw, self.max_yaw_rad))

    def check_force(self, wrench: Sequence[float]) -> Optional[str]:
        """Return why the arm must stop for this TCP wrench reading, or None."""
        w = np.asarray(wrench, dtype=float)
        if w.shape != (6,) or not np.all(np.isfinite(w)):
            return 'the TCP force reading is not finite or not 6 values'
        force = float(np.linalg.norm(w[:3]))
        if force > self.max_tcp_force_n:
            return 'TCP force %.1f N exceeds max_tcp_force_n %.1f N' % (
                force, self.max_tcp_force_n)
        return None


def _quaternion(rv: Sequence[float]) -> Tuple[float, float, float, float]:
    x, y, z = (float(v) for v in rv)
    theta = math.sqrt(x * x + y * y + z * z)
    if theta < 1e-12:
        return 1.0, 0.0, 0.0, 0.0
    s = math.sin(0.5 * theta) / theta
    return math.cos(0.5 * theta), x * s, y * s, z * s


def rotation_angle(rv_a: Sequence[float], rv_b: Sequence[float]) -> float:
    """Angle (rad) of the rotation between two orientations given as rotation vectors."""
    qa, qb = _quaternion(rv_a), _quaternion(rv_b)
    dot = abs(sum(a * b for a, b in zip(qa, qb)))
    return 2.0 * math.acos(min(1.0, dot))


def _quaternion_product(a, b) -> Tuple[float, float, float, float]:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def tilt_and_yaw(reference: Sequence[float], rotvec: Sequence[float]) -> Tuple[float, float]:
    """
    Return (tilt, yaw) of ``rotvec`` from ``reference`` (rotation vectors, base frame), rad.

    The relative rotation in the reference's tool frame is split into a swing (which
    moves the tool axis, z: its angle is the tilt) and a twist about z (the yaw, signed).
    """
    w, x, y, z = _quaternion(reference)
    rel = _quaternion_product((w, -x, -y, -z), _quaternion(rotvec))
    rw, rx, ry, rz = rel
    # The swing's scalar part is hypot(rw, rz), so its angle is 2 asin(hypot(rx, ry)).
    tilt = 2.0 * math.asin(min(1.0, math.hypot(rx, ry)))
    yaw = 2.0 * math.atan2(rz, rw)
    yaw = (yaw + math.pi) % (2.0 * math.pi) - math.pi
    return abs(tilt), yaw
