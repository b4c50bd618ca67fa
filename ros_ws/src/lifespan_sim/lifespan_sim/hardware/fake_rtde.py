"""
A model of ur_rtde 1.6.5 and the UR e-Series controller behind it, on a virtual clock.

:class:`FakeUr` holds the arm; :meth:`FakeUr.control` and :meth:`FakeUr.receive` give
objects with the methods of ``RTDEControlInterface`` and ``RTDEReceiveInterface`` that the
hardware path uses, and :attr:`FakeUr.clock` is the clock both the fake and
:class:`~lifespan_sim.hardware.arm.UrArm` read. Time only passes through
``clock.sleep`` (and through blocking commands, which last as long as they take), in
controller cycles of 2 ms (500 Hz, ``RTDEControlInterface`` on e-Series).

It is meant to be no kinder than the arm. Each rule, with the source it follows
(``rtde_control_interface.cpp`` = ur_rtde's ``src/rtde_control_interface.cpp``,
``script`` = its ``scripts/rtde_control.script``):

1. **Commands need the control script.** ``sendCommand`` returns False with "RTDE control
   script is not running!" when ``isProgramRunning()`` is false (cpp, ``sendCommand``,
   last ``else``). Nothing restarts it but ``reuploadScript()`` or ``reconnect()``.
2. **Stops refuse commands.** While protective or emergency stopped, ``sendCommand``
   returns False (cpp, ``sendCommand``: ``isProtectiveStopped() || isEmergencyStopped()``).
   A protective or emergency stop also ends the control script, so the arm needs the
   operator (unlock on the pendant) and then ``reuploadScript()``.
3. **The watchdog stops the script.** ``setWatchdog(f)`` runs
   ``rtde_set_watchdog("input_int_register_0", f, "stop")`` (script, cmd 35): when no
   RTDE input arrives for 1/f s, the controller stops the program. Every command and
   ``sendClearCommand`` writes that register; a *blocking* move sends nothing until it is
   done (cpp, ``sendCommand`` waits for ``UR_CONTROLLER_DONE_WITH_CMD``), so a blocking
   move longer than 1/f s is cut by the watchdog and returns False.
4. **Moves last their profile.** ``moveL`` follows a trapezoidal speed profile at
   ``speed`` and ``acceleration`` along the longer of its translation (m, m/s, m/s^2) and
   its rotation (rad, rad/s, rad/s^2), both interpolated over the same time. That is how
   URScript's ``movel`` times a move whose orientation changes more than its position
   (the URScript manual's movel); it is the rule to check on URSim first (checklist).
   ``speed`` outside [0, 3] m/s or ``acceleration`` outside [0, 150] m/s^2 raises
   ValueError (cpp, ``verifyValueIsWithin`` throws ``std::range_error``).
5. **Asynchronous moves.** ``moveL(..., asynchronous=True)`` returns once the script has
   started the move thread (script, cmd 3 ``run move_thread()``) and the move then runs
   with the clock; ``getAsyncOperationProgress()`` is >= 0 while it runs and < 0 when it
   is done. A new move replaces a running one (script ``stop_async_move``). ``stopL(a)``
   decelerates at ``a`` from the current speed and blocks until the arm stands.
6. **stopScript ends control** (cpp ``stopScript``: STOP_SCRIPT, then waits until the
   program no longer runs); every later command returns False (rule 1).
7. **Receive getters never fail.** ``RTDEReceiveInterface::getActualTCPPose`` and the
   others return the last received state (``robot_state_``), also after the link was
   lost: a lost link shows only in ``isConnected()``. Control commands on a lost link
   raise RuntimeError (``sendCommand`` calls ``reconnect()``, which throws when the
   controller cannot be reached). A lost link also starves the watchdog (rule 3).
8. **The controller's own force limit.** A TCP force above the safety configuration's
   limit (``safety_force_limit_n``, 150 N: the e-Series default "Force" limit in Normal
   mode) is a protective stop (rule 2).
10. **zeroFtSensor** (``RTDEControlInterface::zeroFtSensor``, URScript
    ``zero_ftsensor()``): the reading at that moment is subtracted from every later
    ``getActualTCPForce``. The controller's own force limit (rule 8) acts on the wrench
    itself, not on the zeroed reading.
9. **Unlocking a protective stop** is refused within 5 s of the stop (the dashboard
   server's "Cannot unlock protective stop until 5s after occurrence").
   After an emergency stop the arm is powered off; the operator releases the button,
   powers on and releases the brakes (:meth:`FakeUr.operator_clear` does all three).

Test hooks: :meth:`FakeUr.trigger_protective_stop`, :meth:`FakeUr.trigger_emergency_stop`,
:meth:`FakeUr.lose_link` / :meth:`FakeUr.restore_link`, :attr:`FakeUr.force_fn` (the TCP
wrench as a function of the fake, e.g. of its pose or time), ``contact_force`` (a
constant wrench once the arm has moved), ``nan_reading``; :attr:`FakeUr.events` logs
what the controller did, with virtual times.
"""

import math
import threading
import time
from typing import Callable, List, Optional

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

#: ur_rtde's SafetyMode values (getSafetyMode).
SAFETY_NORMAL, SAFETY_PROTECTIVE_STOP, SAFETY_ROBOT_EMERGENCY_STOP = 1, 3, 7
#: ur_rtde's RobotMode values (getRobotMode).
ROBOT_POWER_OFF, ROBOT_RUNNING = 3, 7
CONTROLLER_CYCLE_S = 0.002
UR_TOOL_VELOCITY_MAX, UR_TOOL_ACCELERATION_MAX = 3.0, 150.0
UNLOCK_DELAY_S = 5.0


class OperatorRefused(RuntimeError):
    """What the pendant or the dashboard server refuses (e.g. an unlock too early)."""


class VirtualClock:
    """
    The fake's time: ``sleep`` advances the arm; ``now`` reads it.

    :param real_time_factor: each virtual second also sleeps this many real seconds, so
        a thread that idles on this clock (UrArm's watchdog keep-alive) does not spin.
    """

    def __init__(self, arm: 'FakeUr', real_time_factor: float = 0.05):
        self.arm, self.real_time_factor = arm, float(real_time_factor)

    def now(self) -> float:
        """Return the virtual time, s."""
        return self.arm.t

    def sleep(self, seconds: float) -> None:
        """Advance the arm by ``seconds`` of virtual time."""
        if seconds > 0:
            self.arm.advance(seconds)
            if self.real_time_factor > 0:
                time.sleep(seconds * self.real_time_factor)


class FakeUr:
    """The arm and its controller (see the module docstring)."""

    def __init__(self, pose=(0.3, 0.0, 0.3, 3.14159, 0.0, 0.0),
                 safety_force_limit_n: float = 150.0, real_time_factor: float = 0.05):
        self.pose = np.asarray(pose, dtype=float)
        self.t = 0.0
        self.safety_force_limit_n = float(safety_force_limit_n)
        #: joint angles the fake reports (it has no kinematics: they do not follow moves)
        self.q = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
        self.commands: List[tuple] = []
        self.events: List[tuple] = []
        self.program_running = True           # the constructor uploads the script
        self.protective_stop = False
        self.emergency_stop = False
        self.robot_mode = ROBOT_RUNNING
        self.connected = True                 # what the interfaces believe
        self.link_up = True                   # whether the controller can be reached
        self.nan_reading = False
        self.contact_force = None
        self.force_fn: Optional[Callable[['FakeUr'], object]] = None
        self.watchdog_period_s: Optional[float] = None
        self._last_input = 0.0
        self._stopped_at = -math.inf
        self._motion = None
        self._stale = None
        self.moved = False
        self.wrench = np.zeros(6)
        #: subtracted from getActualTCPForce (rule 10), set by zeroFtSensor
        self.ft_offset = np.zeros(6)
        #: called with the pose at every controller cycle that moved the arm (scenes)
        self.observers: List[Callable] = []
        self.lock = threading.RLock()
        self.clock = VirtualClock(self, real_time_factor)

    # -- the controller ------------------------------------------------------------------
    def _event(self, what: str, detail: str = '') -> None:
        self.events.append((round(self.t, 6), what, detail))

    def advance(self, seconds: float) -> None:
        """Run the controller for ``seconds`` in 2 ms cycles."""
        with self.lock:
            end = self.t + seconds
            while self.t < end - 1e-12:
                dt = min(CONTROLLER_CYCLE_S, end - self.t)
                self.t += dt
                self._cycle(dt)

    def _cycle(self, dt: float) -> None:
        m = self._motion
        if m is not None:
            self._move_cycle(m, dt)
        self.wrench = self._force()
        if self.program_running and self.watchdog_period_s is not None \
                and self.t - self._last_input > self.watchdog_period_s + 1e-9:
            self._end_program('watchdog: no RTDE input for %.3f s' % (self.t - self._last_input))
        if float(np.linalg.norm(self.wrench[:3])) > self.safety_force_limit_n \
                and not self.protective_stop:
            self.trigger_protective_stop('TCP force %.0f N over the safety limit %.0f N' % (
                np.linalg.norm(self.wrench[:3]), self.safety_force_limit_n))

    def _move_cycle(self, m: dict, dt: float) -> None:
        remaining = m['length'] - m['s']
        if m['stopping'] is not None:
            m['v'] = max(0.0, m['v'] - m['stopping'] * dt)
        elif m['v'] * m['v'] / (2.0 * m['a']) >= remaining:
            m['v'] = max(0.0, m['v'] - m['a'] * dt)
            if m['v'] == 0.0 and remaining > 1e-9:      # creep the last micrometres
                m['v'] = min(m['a'] * dt, remaining / dt)
        else:
            m['v'] = min(m['vmax'], m['v'] + m['a'] * dt)
        m['s'] = min(m['length'], m['s'] + m['v'] * dt)
        f = m['s'] / m['length'] if m['length'] > 0 else 1.0
        self.pose = np.concatenate([m['p0'] + f * (m['p1'] - m['p0']),
                                    m['slerp']([f]).as_rotvec()[0]])
        self.moved = True
        for observe in self.observers:
            observe(self.pose)
        if m['s'] >= m['length'] - 1e-12 or (m['stopping'] is not None and m['v'] == 0.0):
            self._motion = None
            self._event('motion_end', 'stopped' if m['stopping'] is not None else 'arrived')

    def _force(self) -> np.ndarray:
        if self.force_fn is not None:
            return np.asarray(self.force_fn(self), dtype=float)
        if self.contact_force is not None and self.moved:
            return np.asarray(self.contact_force, dtype=float)
        return np.zeros(6)

    def _halt(self) -> None:
        if self._motion is not None:
            self._motion = None
            self._event('motion_end', 'halted')

    def _end_program(self, why: str) -> None:
        self.program_running = False
        self._halt()
        self._event('program_stopped', why)

    def speed(self) -> float:
        """Return the path speed of the running move (m/s or rad/s; 0 at rest)."""
        return 0.0 if self._motion is None else float(self._motion['v'])

    # -- test and operator hooks ---------------------------------------------------------
    def trigger_protective_stop(self, why: str = 'protective stop') -> None:
        """Stop the arm as the controller does (rule 2): commands fail until cleared."""
        self.protective_stop = True
        self._stopped_at = self.t
        self._end_program(why)
        self._event('protective_stop', why)

    def trigger_emergency_stop(self) -> None:
        """Press the emergency stop button: the arm powers off (rule 9)."""
        self.emergency_stop = True
        self.robot_mode = ROBOT_POWER_OFF
        self._end_program('emergency stop')
        self._event('emergency_stop')

    def operator_clear(self) -> None:
        """
        Do what the operator does on the pendant.

        Unlock a protective stop (refused within 5 s of it), or release an emergency stop,
        power on and release the brakes.
        """
        if self.protective_stop:
            if self.t - self._stopped_at < UNLOCK_DELAY_S - 1e-6:
                raise OperatorRefused('Cannot unlock protective stop until 5s after '
                                      'occurrence. Always inspect cause of protective stop '
                                      'before unlocking')
            self.protective_stop = False
            self._event('unlocked')
        if self.emergency_stop:
            self.emergency_stop = False
            self.robot_mode = ROBOT_RUNNING
            self._event('emergency_stop_released')

    def lose_link(self) -> None:
        """Drop the network: getters go stale, commands raise, the watchdog starves."""
        self.link_up = False
        self.connected = False
        self._stale = (self.pose.copy(), self.wrench.copy())
        self._event('link_lost')

    def restore_link(self) -> None:
        """Bring the network back; the interfaces stay disconnected until ``reconnect``."""
        self.link_up = True
        self._event('link_restored')

    # -- the interfaces ------------------------------------------------------------------
    def _send(self, name: str, *args, blocking: bool = True) -> bool:
        """One ``sendCommand``: False or RuntimeError as ur_rtde does (rules 1, 2, 7)."""
        with self.lock:
            if not (self.connected and self.link_up):
                self.connected = False
                raise RuntimeError('RTDEControlInterface: Robot is disconnected, '
                                   'reconnecting... Could not recover from losing connection')
            self.commands.append((name,) + args)
            if not self.program_running:
                return False
            if self.protective_stop or self.emergency_stop:
                return False
            self._last_input = self.t
            if blocking:                 # the script processes it in one cycle
                self.advance(CONTROLLER_CYCLE_S)
                self._last_input = self.t
            return self.program_running

    def _start_move(self, pose, speed: float, acceleration: float) -> None:
        target = np.asarray(pose, dtype=float)
        p0, p1 = self.pose[:3].copy(), target[:3]
        rotations = Rotation.from_rotvec(np.stack([self.pose[3:], target[3:]]))
        angle = float((rotations[0].inv() * rotations[1]).magnitude())
        length = max(float(np.linalg.norm(p1 - p0)), angle)
        self._halt()
        self._motion = {'p0': p0, 'p1': p1, 'slerp': Slerp([0.0, 1.0], rotations),
                        'length': length, 's': 0.0, 'v': 0.0, 'vmax': float(speed),
                        'a': float(acceleration), 'stopping': None}
        self._event('motion_start', 'length %.4f at %.3f' % (length, speed))
        for observe in self.observers:
            observe(self.pose)
        if length <= 0.0:
            self._motion = None

    def _wait_motion(self) -> bool:
        """Block while the move runs (no RTDE input meanwhile: rule 3)."""
        while self._motion is not None and self.program_running:
            self.advance(CONTROLLER_CYCLE_S)
        ok = self.program_running and not (self.protective_stop or self.emergency_stop)
        if ok:
            self._last_input = self.t    # sendClearCommand
        return ok

    def control(self):
        """Return an object with RTDEControlInterface's methods (rules 1-7)."""
        return _Control(self)

    def _start_script(self) -> None:
        """Run the sent script, only with no stop active and the arm powered (rule 2)."""
        if self.protective_stop or self.emergency_stop or self.robot_mode != ROBOT_RUNNING:
            self._event('script_not_started', 'a stop is active or the arm is off')
            return
        self.program_running = True
        self._last_input = self.t
        self._event('program_started')

    def receive(self):
        """Return an object with RTDEReceiveInterface's methods (rule 7: never raise)."""
        arm = self

        def state():
            if arm._stale is not None:
                return arm._stale
            return arm.pose, arm.wrench

        class Receive:
            def getActualTCPPose(self):
                return [float('nan')] * 6 if arm.nan_reading else state()[0].tolist()

            def getActualQ(self):
                return [float('nan')] * 6 if arm.nan_reading else arm.q.tolist()

            def getActualTCPForce(self):
                return (state()[1] - arm.ft_offset).tolist()

            def isProtectiveStopped(self):
                return arm.protective_stop if arm._stale is None else False

            def isEmergencyStopped(self):
                return arm.emergency_stop if arm._stale is None else False

            def getSafetyMode(self):
                if arm.emergency_stop:
                    return SAFETY_ROBOT_EMERGENCY_STOP
                return SAFETY_PROTECTIVE_STOP if arm.protective_stop else SAFETY_NORMAL

            def getRobotMode(self):
                return arm.robot_mode

            def isConnected(self):
                return arm.connected

            def reconnect(self):
                if not arm.link_up:
                    raise RuntimeError('RTDEReceiveInterface: could not connect')
                arm.connected = True
                arm._stale = None
                return True

        return Receive()

    def moves(self) -> List[np.ndarray]:
        """Return the targets of every moveL sent."""
        return [np.asarray(c[1]) for c in self.commands if c[0] == 'moveL']


class _Control:
    """RTDEControlInterface's methods on a :class:`FakeUr` (rules 1-7)."""

    def __init__(self, arm: 'FakeUr'):
        self._arm = arm

    def setWatchdog(self, min_frequency=10.0):
        ok = self._arm._send('setWatchdog', float(min_frequency))
        if ok:
            self._arm.watchdog_period_s = 1.0 / float(min_frequency)
        return ok

    def kickWatchdog(self):
        return self._arm._send('kickWatchdog', blocking=False)

    def moveL(self, pose, speed=0.25, acceleration=1.2, asynchronous=False):
        pose = [float(v) for v in pose]
        if len(pose) != 6:
            raise TypeError('moveL(): incompatible function arguments')
        for value, high in ((speed, UR_TOOL_VELOCITY_MAX),
                            (acceleration, UR_TOOL_ACCELERATION_MAX)):
            if not (0.0 <= value <= high):
                raise ValueError('The value is not within [0;%g]' % high)
        with self._arm.lock:
            if not self._arm._send('moveL', tuple(pose), speed, acceleration,
                                   bool(asynchronous)):
                return False
            self._arm._start_move(pose, speed, acceleration)
            if asynchronous:
                return True
            return self._arm._wait_motion()

    def stopL(self, a=10.0, asynchronous=False):
        with self._arm.lock:
            if not self._arm._send('stopL', float(a), bool(asynchronous)):
                return False
            if self._arm._motion is not None:
                self._arm._motion['stopping'] = float(a)
            if asynchronous:
                return True
            return self._arm._wait_motion()

    def servoStop(self, a=10.0):
        return self.stopL(a)

    def getAsyncOperationProgress(self):
        if not (self._arm.connected and self._arm.link_up):
            raise RuntimeError('RTDEControlInterface: Robot is disconnected')
        return 0 if self._arm._motion is not None else -1

    def isProgramRunning(self):
        return self._arm.program_running

    def stopScript(self):
        with self._arm.lock:
            self._arm._send('stopScript', blocking=False)
            if self._arm.program_running:
                self._arm._end_program('stopScript')

    def reuploadScript(self):
        with self._arm.lock:
            if not (self._arm.connected and self._arm.link_up):
                raise RuntimeError('RTDEControlInterface: Robot is disconnected')
            self._arm.commands.append(('reuploadScript',))
            if self._arm.program_running:
                self._arm._end_program('reuploadScript: the running script is killed')
            self._arm.advance(0.1)      # "Wait until terminated" (100 ms)
            self._arm._start_script()
            return True           # the script was sent; whether it runs is apart

    def isConnected(self):
        return self._arm.connected

    def reconnect(self):
        with self._arm.lock:
            if not self._arm.link_up:
                raise RuntimeError('RTDEControlInterface: could not connect to the '
                                   'robot')
            self._arm.connected = True
            self._arm._stale = None
            self._arm.commands.append(('reconnect',))
            if not self._arm.program_running:
                self._arm._start_script()
            return True

    def zeroFtSensor(self):
        done = self._arm._send('zeroFtSensor')
        if done:
            self._arm.ft_offset = self._arm.wrench.copy()
        return done
