"""
A fake at the ur_rtde interface, for tests: it records commands and can misbehave.

:class:`FakeUr` holds the arm's state; :meth:`FakeUr.control` and :meth:`FakeUr.receive`
give objects with the methods of ``RTDEControlInterface`` and ``RTDEReceiveInterface``
that the hardware path uses, with ur_rtde's behaviour: commands return False during a
protective or emergency stop (they do not raise), a lost connection raises RuntimeError.
Faults to inject: ``protective_stop``, ``emergency_stop``, ``connected = False``,
``nan_reading``, and ``contact_force`` (the TCP force reported after a move).
"""

from typing import List

import numpy as np


class FakeUr:
    """The fake arm (see the module docstring)."""

    def __init__(self, pose=(0.3, 0.0, 0.3, 3.14159, 0.0, 0.0)):
        self.pose = np.asarray(pose, dtype=float)
        self.wrench = np.zeros(6)
        #: joint angles the fake reports (it has no kinematics: they do not follow moves)
        self.q = np.array([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])
        self.commands: List[tuple] = []
        self.protective_stop = False
        self.emergency_stop = False
        self.connected = True
        self.nan_reading = False
        self.contact_force = None

    def _link(self):
        if not self.connected:
            raise RuntimeError('RTDE connection lost')

    def _stopped(self) -> bool:
        return self.protective_stop or self.emergency_stop

    def control(self):
        """Return an object with RTDEControlInterface's methods."""
        arm = self

        class Control:
            def setWatchdog(self, min_frequency=10.0):
                arm._link()
                arm.commands.append(('setWatchdog', min_frequency))
                return not arm._stopped()

            def kickWatchdog(self):
                arm._link()
                arm.commands.append(('kickWatchdog',))
                return not arm._stopped()

            def moveL(self, pose, speed=0.25, acceleration=1.2, asynchronous=False):
                arm._link()
                if arm._stopped():
                    return False
                arm.commands.append(('moveL', tuple(pose), speed, acceleration))
                arm.pose = np.asarray(pose, dtype=float)
                if arm.contact_force is not None:
                    arm.wrench = np.asarray(arm.contact_force, dtype=float)
                return True

            def servoStop(self, a=10.0):
                arm._link()
                arm.commands.append(('servoStop',))
                return True

            def stopScript(self):
                arm._link()
                arm.commands.append(('stopScript',))

        return Control()

    def receive(self):
        """Return an object with RTDEReceiveInterface's methods."""
        arm = self

        class Receive:
            def getActualTCPPose(self):
                arm._link()
                return [float('nan')] * 6 if arm.nan_reading else arm.pose.tolist()

            def getActualQ(self):
                arm._link()
                return [float('nan')] * 6 if arm.nan_reading else arm.q.tolist()

            def getActualTCPForce(self):
                arm._link()
                return arm.wrench.tolist()

            def isProtectiveStopped(self):
                arm._link()
                return arm.protective_stop

            def isEmergencyStopped(self):
                arm._link()
                return arm.emergency_stop

        return Receive()

    def moves(self) -> List[np.ndarray]:
        """Return the targets of every moveL sent."""
        return [np.asarray(c[1]) for c in self.commands if c[0] == 'moveL']
