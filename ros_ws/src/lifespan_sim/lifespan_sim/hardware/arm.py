"""
The UR5e through ur_rtde, behind the safety envelope, watched while it moves.

:class:`UrArm` takes the two ur_rtde interfaces (``RTDEControlInterface``,
``RTDEReceiveInterface``, or :mod:`~lifespan_sim.hardware.fake_rtde` in tests) and a clock
(:class:`WallClock` on the robot, the fake's virtual clock in tests). Every move goes
through :class:`~lifespan_sim.hardware.envelope.SafetyEnvelope` first, then runs as an
*asynchronous* ``moveL`` under a monitoring loop at ``loop_hz`` (default 125 Hz) that

- kicks ur_rtde's watchdog (``setWatchdog`` arms ``rtde_set_watchdog(..., "stop")``: the
  control script stops if no RTDE input arrives for 1/f s; a blocking ``moveL`` sends
  none while it runs, so a blocking move longer than 1/f s would be cut);
- samples ``getActualTCPForce`` and ``getActualTCPPose`` every period and returns the
  series (:class:`Motion`), its peak force and the last wrench;
- stops the arm (``stopL``) at the first sample with a force over ``max_tcp_force_n``.

The watchdog is armed at ``loop_hz / watchdog_divisor`` (25 Hz at 125 Hz: 40 ms without a
kick stops the script). Between moves a keep-alive thread kicks it at the loop rate, so a
pause (a camera starting, a learner thinking) does not stop the script, while a dead
process does. Every ur_rtde call is made under one lock (the interfaces are not
thread-safe).

ur_rtde returns False from a command during a stop, and when the control script is not
running, instead of raising; every return value is checked, and a False, a stop, a lost
link (``isConnected()``: the receive getters keep returning the last state after a link is
lost) or a non-finite reading raises :class:`RobotFault`. Nothing is unlocked here (that is
the operator's, on the pendant). After the operator has cleared the cause,
:meth:`UrArm.clear_fault` reconnects if needed, re-uploads the control script, re-arms
the watchdog and checks that the arm is ready; a fault that remains is named.
:meth:`UrArm.stop` (``stopL`` and ``stopScript``, each tried) is for ``finally`` blocks
and signals.

Rotation: a ``moveL`` is timed by the longer of its translation and its rotation, with
``speed`` and ``acceleration`` read as m/s and m/s^2 for the one and rad/s and rad/s^2
for the other (see rule 4 of :mod:`~lifespan_sim.hardware.fake_rtde`), so a rotation-only
door step gets an angular speed instead of crawling at 1 mm/s.
"""

from dataclasses import dataclass, field
import threading
import time
from typing import List, Optional, Tuple

from lifespan_sim.hardware.envelope import rotation_angle, SafetyEnvelope
import numpy as np


class RobotFault(RuntimeError):
    """The arm cannot go on (stop, refused command, lost connection, bad reading)."""


class WallClock:
    """Real time: ``now`` is ``time.monotonic``, ``sleep`` is ``time.sleep``."""

    @staticmethod
    def now() -> float:
        """Return monotonic seconds."""
        return time.monotonic()

    @staticmethod
    def sleep(seconds: float) -> None:
        """Sleep for ``seconds``."""
        if seconds > 0:
            time.sleep(seconds)


@dataclass
class Motion:
    """
    What the monitoring loop saw during one move.

    :param times: sample times from the move's start, s.
    :param wrenches: TCP wrench samples (n, 6), N and N m.
    :param poses: TCP pose samples (n, 6).
    """

    times: List[float] = field(default_factory=list)
    wrenches: List[np.ndarray] = field(default_factory=list)
    poses: List[np.ndarray] = field(default_factory=list)

    @property
    def peak_force_n(self) -> float:
        """Return the largest sampled |F| (0 when nothing was sampled)."""
        return max((float(np.linalg.norm(w[:3])) for w in self.wrenches), default=0.0)

    @property
    def wrench(self) -> np.ndarray:
        """Return the last sample of the TCP force and torque (zeros if none)."""
        return self.wrenches[-1] if self.wrenches else np.zeros(6)


class MotionFault(RobotFault):
    """A fault during a move; :attr:`motion` holds what was sampled until then."""

    def __init__(self, message: str, motion: Motion):
        super().__init__(message)
        self.motion = motion


def move_profile(distance_m: float, angle_rad: float, duration_s: float,
                 max_speed_m_s: float, max_turn_rad_s: float) -> Tuple[float, float]:
    """
    Return (speed, acceleration) for a moveL that takes about ``duration_s``.

    A trapezoid with a third of the time each to accelerate, cruise and decelerate: peak
    1.5 L / T, acceleration 4.5 L / T^2, on the longer of the translation (m) and the
    rotation (rad). The peak is capped by the envelope's speed (or turning rate), so a move
    at the envelope's mean speed takes somewhat longer than ``duration_s``.
    """
    translation = distance_m >= angle_rad
    length = max(distance_m, angle_rad, 1e-6)
    cap = max_speed_m_s if translation else max_turn_rad_s
    speed = min(1.5 * length / duration_s, cap)
    acceleration = min(max(4.5 * length / duration_s ** 2, 0.1), 4.0)
    return float(speed), float(acceleration)


class UrArm:
    """
    Checked, monitored Cartesian moves of a UR arm (see the module docstring).

    :param control: an ``RTDEControlInterface`` (or its fake).
    :param receive: an ``RTDEReceiveInterface`` (or its fake).
    :param envelope: the limits every command is checked against.
    :param clock: ``now()`` and ``sleep(s)``; the fake's virtual clock in tests.
    :param loop_hz: the monitoring loop's rate (>= 100 Hz).
    :param watchdog_divisor: the watchdog is armed at ``loop_hz / watchdog_divisor``.
    :param stop_deceleration: ``stopL``'s deceleration, m/s^2.
    :param keepalive: kick the watchdog from a thread between moves.
    """

    def __init__(self, control, receive, envelope: SafetyEnvelope = SafetyEnvelope(),
                 clock=None, loop_hz: float = 125.0, watchdog_divisor: float = 5.0,
                 stop_deceleration: float = 10.0, keepalive: bool = True):
        if not (100.0 <= loop_hz <= 500.0) or watchdog_divisor < 1.0:
            raise ValueError('loop_hz must lie in [100, 500] Hz and watchdog_divisor >= 1')
        self.control, self.receive, self.envelope = control, receive, envelope
        self.clock = clock or WallClock()
        self.period_s = 1.0 / float(loop_hz)
        self.watchdog_hz = float(loop_hz) / float(watchdog_divisor)
        self.stop_deceleration = float(stop_deceleration)
        self.lock = threading.RLock()
        self._closing = threading.Event()
        self.last_motion = Motion()
        with self.lock:
            self._call(self.control.setWatchdog, 'setWatchdog', self.watchdog_hz)
        self._thread = None
        if keepalive:
            self._thread = threading.Thread(target=self._keep_alive, name='ur_watchdog',
                                            daemon=True)
            self._thread.start()

    # -- ur_rtde calls -------------------------------------------------------------------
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
            raise RobotFault('%s was refused by the controller (the control script is not '
                             'running: a stop or the watchdog ended it; clear the fault)'
                             % what)

    def _keep_alive(self) -> None:
        while not self._closing.is_set():
            with self.lock:
                try:           # a refused kick shows at the next command's check_ready
                    self._query(self.control.kickWatchdog, 'kickWatchdog')
                except RobotFault:
                    pass
            self.clock.sleep(self.period_s)

    def check_stops(self) -> None:
        """Raise RobotFault during a stop, on a lost link, or with no control script."""
        if not self._query(self.receive.isConnected, 'isConnected') or \
                not self._query(self.control.isConnected, 'isConnected'):
            raise RobotFault('the connection to the robot is lost (check the network, then '
                             'clear the fault)')
        if self._query(self.receive.isEmergencyStopped, 'isEmergencyStopped'):
            raise RobotFault('emergency stop: release it, power on and release the brakes '
                             'on the pendant, then clear the fault')
        if self._query(self.receive.isProtectiveStopped, 'isProtectiveStopped'):
            raise RobotFault('protective stop: find the cause, unlock it on the pendant '
                             '(never done automatically), then clear the fault')

    def check_ready(self) -> None:
        """Raise RobotFault unless the arm can take a command now."""
        self.check_stops()
        if not self._query(self.control.isProgramRunning, 'isProgramRunning'):
            raise RobotFault('the control script is not running (a stop or the watchdog '
                             'ended it): clear the fault')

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

    # -- moves ---------------------------------------------------------------------------
    def move_to(self, target, duration_s: float) -> Motion:
        """
        Move linearly to ``target`` in about ``duration_s``, watched; return the samples.

        EnvelopeError (nothing sent) if the move is outside the envelope; MotionFault (the
        arm stopped) on a stop, a refused command, a lost link or a force over the limit.
        """
        with self.lock:
            self.check_ready()
            pose, wrench = self.state()
            self.envelope.check_move(pose, target, duration_s)      # raises: nothing sent
            motion = Motion([0.0], [wrench], [pose])
            self._check_force(wrench, motion)
            target = [float(v) for v in target]
            distance = float(np.linalg.norm(np.asarray(target[:3]) - pose[:3]))
            angle = rotation_angle(pose[3:], target[3:])
            speed, acceleration = move_profile(distance, angle, duration_s,
                                               self.envelope.max_tcp_speed_m_s,
                                               self.envelope.max_tcp_turn_rad_s)
            self._call(self.control.kickWatchdog, 'kickWatchdog')
            self._call(self.control.moveL, 'moveL', target, speed, acceleration, True)
            self._watch(motion, np.asarray(target), 3.0 * duration_s + 1.0)
            self.last_motion = motion
            return motion

    def _watch(self, motion: Motion, target: np.ndarray, timeout_s: float) -> None:
        t0 = self.clock.now()
        tick = 0
        while True:
            tick += 1                 # sleep to the next tick: the loop holds its rate
            self.clock.sleep(max(0.0, t0 + tick * self.period_s - self.clock.now()))
            try:
                self._call(self.control.kickWatchdog, 'kickWatchdog')
                pose, wrench = self.state()
                self.check_stops()
            except RobotFault as exc:
                raise MotionFault(str(exc), motion) from exc
            motion.times.append(self.clock.now() - t0)
            motion.wrenches.append(wrench)
            motion.poses.append(pose)
            self._check_force(wrench, motion)
            if self._query(self.control.getAsyncOperationProgress,
                           'getAsyncOperationProgress') < 0:
                break
            if self.clock.now() - t0 > timeout_s:
                self._stop_motion()
                raise MotionFault('the move did not finish within %.1f s: the arm was stopped'
                                  % timeout_s, motion)
        pose, _ = self.state()
        if float(np.linalg.norm(pose[:3] - target[:3])) > 2e-3 or \
                rotation_angle(pose[3:], target[3:]) > 0.01:
            raise MotionFault('the move ended %.1f mm and %.2f rad short of its target '
                              '(stopped by the controller?)' % (
                                  1e3 * np.linalg.norm(pose[:3] - target[:3]),
                                  rotation_angle(pose[3:], target[3:])), motion)

    def travel(self, target) -> Motion:
        """
        Move to ``target`` at 80% of the envelope's speeds (reset legs); see move_to.

        A turn larger than the envelope's ``max_rotation_rad`` per command (a policy may
        leave the tool turned by up to ``max_yaw_rad``) goes in equal legs, each at most
        90% of it: position interpolated linearly, rotation along the shortest arc.
        Returns the last leg's motion.
        """
        from scipy.spatial.transform import Rotation, Slerp
        with self.lock:
            pose, _ = self.state()
        env = self.envelope
        target = np.asarray(target, dtype=float)
        angle = rotation_angle(pose[3:], target[3:])
        legs = max(1, int(np.ceil(angle / (0.9 * env.max_rotation_rad))))
        turn = Slerp([0.0, 1.0], Rotation.from_rotvec([pose[3:], target[3:]]))
        start, motion = np.asarray(pose[:3], dtype=float), None
        for k in range(1, legs + 1):
            f = k / legs
            leg = np.concatenate([start + f * (target[:3] - start),
                                  turn([f]).as_rotvec()[0]]) if k < legs else target
            with self.lock:
                here, _ = self.state()
            distance = float(np.linalg.norm(leg[:3] - here[:3]))
            turned = rotation_angle(here[3:], leg[3:])
            motion = self.move_to(leg, max(env.min_move_duration_s,
                                           1.25 * distance / env.max_tcp_speed_m_s,
                                           1.25 * turned / env.max_tcp_turn_rad_s))
        return motion

    def _check_force(self, wrench, motion: Motion) -> None:
        why = self.envelope.check_force(wrench)
        if why:
            self._stop_motion()
            raise MotionFault(why + '; the arm was stopped', motion)

    def _stop_motion(self) -> None:
        try:
            self.control.stopL(self.stop_deceleration)
        except RuntimeError:
            pass

    def zero_ft_sensor(self) -> None:
        """Zero the wrist sensor here (``zeroFtSensor``): later wrenches are relative to now."""
        with self.lock:
            self.check_ready()
            self._call(self.control.zeroFtSensor, 'zeroFtSensor')

    def halt(self) -> None:
        """Stop the motion only (``stopL``): the control script goes on."""
        with self.lock:
            self._stop_motion()

    def wait(self, seconds: float) -> None:
        """Idle for ``seconds``, kicking the watchdog every loop period meanwhile."""
        end = self.clock.now() + seconds
        while self.clock.now() < end:
            with self.lock:
                self._call(self.control.kickWatchdog, 'kickWatchdog')
            self.clock.sleep(min(self.period_s, end - self.clock.now()))

    # -- recovery ------------------------------------------------------------------------
    def clear_fault(self) -> str:
        """
        Bring the arm back after the operator cleared a stop; return what was done.

        Reconnects a lost link, re-uploads the control script, re-arms the watchdog and
        checks that the arm takes commands. RobotFault names what still stops it (a stop
        still active, the arm powered off, the script not starting).
        """
        done = []
        with self.lock:
            for name, interface in (('control', self.control), ('receive', self.receive)):
                if not self._query(interface.isConnected, 'isConnected'):
                    self._query(interface.reconnect, 'reconnect')
                    done.append('reconnected %s' % name)
            self.check_stops()
            if self._query(self.receive.getRobotMode, 'getRobotMode') != 7:
                raise RobotFault('the arm is not running (robot mode %d): power it on and '
                                 'release the brakes on the pendant'
                                 % self._query(self.receive.getRobotMode, 'getRobotMode'))
            if not self._query(self.control.isProgramRunning, 'isProgramRunning'):
                self._query(self.control.reuploadScript, 'reuploadScript')
                done.append('re-uploaded the control script')
                t0 = self.clock.now()
                while not self._query(self.control.isProgramRunning, 'isProgramRunning'):
                    if self.clock.now() - t0 > 5.0:
                        raise RobotFault('the control script did not start within 5 s '
                                         '(is the robot in remote control?)')
                    self.clock.sleep(0.01)
            self._call(self.control.setWatchdog, 'setWatchdog', self.watchdog_hz)
            done.append('re-armed the watchdog at %g Hz' % self.watchdog_hz)
            self.check_ready()
            self.state()
        return '; '.join(done)

    def stop(self) -> None:
        """Stop the motion and the control script, each tried even if the other fails."""
        for name, args in (('stopL', (self.stop_deceleration,)), ('stopScript', ())):
            try:
                getattr(self.control, name)(*args)
            except Exception:  # noqa: B902 - stopping must go on whatever the first did
                pass

    def close(self) -> None:
        """Stop the keep-alive thread, then the arm (``stop``)."""
        self._closing.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.stop()


def fault_motion(exc: BaseException) -> Optional[Motion]:
    """Return the samples a MotionFault carries, else None."""
    return getattr(exc, 'motion', None)
