"""
The robot's safety envelope in the simulator: the same file, the same rules, the same stop.

``hardware_node`` drives the UR5e through :class:`~lifespan_sim.hardware.arm.UrArm`,
which checks every command against the
:class:`~lifespan_sim.hardware.envelope.SafetyEnvelope` of
``config/safety_envelope.yaml`` and stops the arm (``stopL``) at the first sample of its
monitoring loop whose TCP force exceeds ``max_tcp_force_n``. Without the same rule in the
simulator a policy learns pushes the robot would never finish (a door yanked at
100-160 N against the 80 N limit). Here, read from the same file by the same reader
(:func:`~lifespan_sim.hardware.envelope.shipped_envelope`):

- **Commands.** Before a step moves, its Cartesian target (the tool frame, base frame,
  rotation vector) is checked with :meth:`SafetyEnvelope.check_move` over the control
  period, around the task's ready orientation: the workspace box, the mean TCP speed and
  turning rate, the rotation per command, the tilt and the turn about the tool axis. A
  refused command moves nothing (UrArm sends nothing); the step ends the episode.
- **Force.** :class:`ForceMonitor` reads the flange force as UrArm's loop does: at
  ``loop_hz`` (125 Hz, UrArm's default) from the start of the move, each reading the
  latest sample of the 500 Hz stream (RTDE ``actual_TCP_force``), which holds the latest
  physics substep's reaction (zero-order hold; the controller's own filtering of that
  stream is not documented by UR and none is added). The first reading above the limit
  stops the move: the arm holds where it is (its measured joints become the target for
  the rest of the control period, as ``stopL`` brings it to rest), and the episode ends.
  A one-substep solver spike (1/240 s) is read by the loop when one of its instants falls
  inside it: about half of the time at 125 Hz (125/240), so it stops the arm about half of
  the time, as an impact of the same length would on the robot.

What the stop means for learning (:meth:`lifespan_sim.tasks.Task.stop_outcome`): a failed
execution, terminal (the arm has halted and the operator must clear it: no state follows),
with a task reward below what completing would return: below any completed execution for
the door (``T lo - (t - 1) hi - (hi - lo)`` at step t, [lo, hi] bounding the reward of a
step that does not end the episode), below holding still from the stop for Object-Moving
(:meth:`lifespan_sim.tasks.ObjectMovingTask.stop_outcome`); the life reward is the
paper's, paid on success only, so none.
"""

from dataclasses import dataclass
import math
from typing import Optional, Sequence

from lifespan_sim.hardware.envelope import (EnvelopeError, SafetyEnvelope,
                                            shipped_envelope)
import numpy as np
from scipy.spatial.transform import Rotation

#: UrArm's monitoring loop rate by default (lifespan_sim.hardware.arm), Hz.
LOOP_HZ = 125.0


def tcp_pose(position: Sequence[float], rotation: np.ndarray) -> np.ndarray:
    """Return (x, y, z, rx, ry, rz): ur_rtde's pose form, from a position and a matrix."""
    return np.concatenate([np.asarray(position, dtype=float),
                           Rotation.from_matrix(rotation).as_rotvec()])


@dataclass(frozen=True)
class EnvelopeStop:
    """
    Why the envelope ended a step.

    :param reason: the envelope's message.
    :param force: True for a force stop (the robot's protective stop: ``robot_fault``),
        False for a refused command (nothing sent).
    :param time_s: when, from the episode's start (s).
    """

    reason: str
    force: bool
    time_s: float


class ForceMonitor:
    """
    UrArm's force check over one move, on the simulator's substeps (module docstring).

    :param envelope: the limits.
    :param loop_hz: the monitoring loop's rate.
    """

    def __init__(self, envelope: SafetyEnvelope, loop_hz: float = LOOP_HZ):
        if not (100.0 <= loop_hz <= 500.0):
            raise ValueError('loop_hz must lie in [100, 500] Hz (UrArm), got %r' % loop_hz)
        self.envelope, self.period_s = envelope, 1.0 / float(loop_hz)
        self._start = 0.0

    def begin(self, start_s: float) -> None:
        """Start a move at ``start_s``: the loop reads at ``start_s + k / loop_hz``."""
        self._start = float(start_s)

    def reads(self, from_s: float, until_s: float) -> bool:
        """Return whether a loop instant falls in [``from_s``, ``until_s``)."""
        k = math.ceil((from_s - self._start) / self.period_s - 1e-9)
        return self._start + k * self.period_s < until_s - 1e-12

    def read(self, from_s: float, until_s: float, wrench: Sequence[float]) -> Optional[str]:
        """Return why the arm stops for a reading held over [from_s, until_s), or None."""
        if not self.reads(from_s, until_s):
            return None
        return self.envelope.check_force(wrench)


class SimEnvelope:
    """
    The envelope of one simulated arm: its commands and its force (module docstring).

    :param envelope: the limits, with the orientation envelope around the task's ready
        orientation (:meth:`SafetyEnvelope.around`).
    :param loop_hz: the force monitor's rate.
    """

    def __init__(self, envelope: SafetyEnvelope, loop_hz: float = LOOP_HZ):
        self.envelope = envelope
        self.monitor = ForceMonitor(envelope, loop_hz)

    @classmethod
    def from_file(cls, path: str = '', ready_rotation: Optional[np.ndarray] = None
                  ) -> 'SimEnvelope':
        """Read ``path`` ('' = the shipped file) and centre it on ``ready_rotation``."""
        envelope = SafetyEnvelope.from_yaml(path or shipped_envelope())
        if ready_rotation is not None:
            envelope = envelope.around(Rotation.from_matrix(ready_rotation).as_rotvec())
        return cls(envelope)

    def check_command(self, current: np.ndarray, target: np.ndarray,
                      duration_s: float) -> str:
        """Return why a move from pose ``current`` to ``target`` is refused, or ''."""
        try:
            self.envelope.check_move(current, target, duration_s)
        except EnvelopeError as exc:
            return str(exc)
        return ''
