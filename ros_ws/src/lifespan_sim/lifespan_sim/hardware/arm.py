"""
The UR5e through ur_rtde, behind the safety envelope.

:class:`UrArm` takes the two ur_rtde interfaces (``RTDEControlInterface``,
``RTDEReceiveInterface``, or :mod:`~lifespan_sim.hardware.fake_rtde` in tests) and makes
every move go through :class:`~lifespan_sim.hardware.envelope.SafetyEnvelope` first.
ur_rtde returns False from a command during a protective or emergency stop instead of
raising: every return value is checked, and a False, a stop, a lost connection or a
non-finite reading raises :class:`RobotFault`. A protective stop is never unlocked here
(that is the operator's, on the pendant). :meth:`UrArm.stop` runs ``servoStop`` and
``stopScript`` directly, each in its own ``try``, for ``finally`` blocks and signals.
"""

from typing import Tuple

from lifespan_sim.hardware.envelope import SafetyEnvelope
import numpy as np


class RobotFault(RuntimeError):
    """The arm cannot go on (stop, refused command, lost connection, bad reading)."""


class UrArm:
    """
    Checked Cartesian moves of a UR arm (see the module docstring).

    :param control: an ``RTDEControlInterface`` (or its fake).
    :param receive: an ``RTDEReceiveInterface`` (or its fake).
    :param envelope: the limits every command is checked against.
    :param acceleration: moveL's TCP acceleration (m/s^2).
    :param watchdog_hz: the controller stops the program if not kicked this often.
    """

    def __init__(self, control, receive, envelope: SafetyEnvelope = SafetyEnvelope(),
                 acceleration: float = 0.5, watchdog_hz: float = 2.0):
        self.control, self.receive, self.envelope = control, receive, envelope
        self.acceleration = float(acceleration)
        self._call(self.control.setWatchdog, 'setWatchdog', float(watchdog_hz))

    @staticmethod
    def _query(fn, what: str, *args):
        try:
            return fn(*args)
        except RuntimeError as exc:             # ur_rtde raises when the link is lost
            raise RobotFault('%s: connection to the robot lost: %s' % (what, exc)) from exc

    def _call(self, fn, what: str, *args):
        """Send a command; a False return (ur_rtde's way to refuse) is a fault."""
        if self._query(fn, what, *args) is False:
            self.check_stops()
            raise RobotFault('%s was refused by the controller' % what)

    def check_stops(self) -> None:
        """Raise RobotFault during a protective or emergency stop."""
        if self._query(self.receive.isEmergencyStopped, 'isEmergencyStopped'):
            raise RobotFault('emergency stop: release it and restart the program by hand')
        if self._query(self.receive.isProtectiveStopped, 'isProtectiveStopped'):
            raise RobotFault('protective stop: find the cause, then unlock it on the '
                             'pendant (never done automatically)')

    def state(self) -> Tuple[np.ndarray, np.ndarray]:
        """Return the TCP pose (x, y, z, rx, ry, rz) and TCP wrench, checked finite."""
        pose = np.asarray(self._query(self.receive.getActualTCPPose, 'getActualTCPPose'),
                          dtype=float)
        wrench = np.asarray(self._query(self.receive.getActualTCPForce, 'getActualTCPForce'),
                            dtype=float)
        if pose.shape != (6,) or wrench.shape != (6,) or not np.all(np.isfinite(pose)) \
                or not np.all(np.isfinite(wrench)):
            raise RobotFault('the robot sent a non-finite or malformed pose or wrench')
        return pose, wrench

    def joints(self) -> np.ndarray:
        """Return the six joint angles (rad, ``getActualQ``), checked finite."""
        q = np.asarray(self._query(self.receive.getActualQ, 'getActualQ'), dtype=float)
        if q.shape != (6,) or not np.all(np.isfinite(q)):
            raise RobotFault('the robot sent non-finite or malformed joint angles')
        return q

    def move_to(self, target, duration_s: float) -> np.ndarray:
        """
        Move linearly to ``target`` in about ``duration_s``; return the wrench after it.

        EnvelopeError (nothing sent) if the move is outside the envelope; RobotFault (the
        arm stopped) on a stop, a refused command or a force over the limit.
        """
        self.check_stops()
        pose, wrench = self.state()
        self.envelope.check_move(pose, target, duration_s)      # raises: nothing sent
        self._check_force(wrench)
        self._call(self.control.kickWatchdog, 'kickWatchdog')
        distance = float(np.linalg.norm(np.asarray(target[:3], float) - pose[:3]))
        speed = min(self.envelope.max_tcp_speed_m_s, max(distance / duration_s, 1e-3))
        self._call(self.control.moveL, 'moveL', [float(v) for v in target], speed,
                   self.acceleration)
        _, wrench = self.state()
        self._check_force(wrench)
        return wrench

    def travel(self, target) -> np.ndarray:
        """Move to ``target`` at 80% of the envelope's speed (reset legs); see move_to."""
        pose, _ = self.state()
        distance = float(np.linalg.norm(np.asarray(target[:3], float) - pose[:3]))
        return self.move_to(target, max(self.envelope.min_move_duration_s,
                                        1.25 * distance / self.envelope.max_tcp_speed_m_s))

    def _check_force(self, wrench) -> None:
        why = self.envelope.check_force(wrench)
        if why:
            self.stop()
            raise RobotFault(why + '; the arm was stopped')

    def stop(self) -> None:
        """Stop servoing and the control script, each tried even if the other fails."""
        for name in ('servoStop', 'stopScript'):
            try:
                getattr(self.control, name)()
            except Exception:  # noqa: B902 - stopping must go on whatever the first did
                pass
