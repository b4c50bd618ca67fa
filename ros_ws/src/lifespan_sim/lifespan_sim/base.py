"""
What the tool-use tasks share.

The simulator connection, the robot with its tool, the Cartesian move of one control
period with contact recording, and the episode's history.

A task subclasses :class:`ToolTaskEnv`, builds its scene in ``__init__`` after calling
``super().__init__``, and calls :meth:`ToolTaskEnv.move` from ``step``.
"""

from dataclasses import dataclass, fields, replace
import math
import os
from typing import List, Optional, Sequence, Tuple

import gymnasium as gym
from lifespan_sim.quiet import silent_stdout
from lifespan_sim.robot import UR5eWithTool
from lifespan_sim.sim_envelope import EnvelopeStop, SimEnvelope, tcp_pose
from lifespan_sim.wrist_sensor import SENSOR_RATE_HZ, SensorNoise, WristSensor
from lifespan_tools.history import LoadHistory
from lifespan_tools.tool import load_tool
from lifespan_tools.wrist import Outline, WristConfig
import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient


#: Where a step's loads come from (:attr:`TaskConfig.loads_from`).
LOADS_FROM = ('contacts', 'wrench')


@dataclass(frozen=True)
class TaskConfig:
    """
    What every task's config has (SI units); tasks subclass it and set their defaults.

    :param tool: built-in tool id or tool YAML path.
    :param control_period_s: time per env step; ``physics_hz`` times it is the substeps.
    :param max_episode_steps: T, the steps before truncation.
    :param max_step_m: the largest translation of one step (action 1.0).
    :param loads_from: where a step's loads come from: ``'contacts'`` (the simulator's
        contact points, the default) or ``'wrench'`` (rebuilt from the flange's F/T
        readings at the UR5e sensor's 500 Hz, :mod:`~lifespan_sim.wrist_sensor`: what the
        real robot can measure).
    :param wrench_noise: with ``loads_from='wrench'``, add the sensor's datasheet noise
        and bias (:class:`~lifespan_sim.wrist_sensor.SensorNoise`).
    :param wrench_smooth_hz: with ``loads_from='wrench'``, the low-pass on the wrench
        before the contacts are rebuilt (0: none).
    :param wrench_line_hz: with ``wrench_noise``, the longer low-pass that places the
        line of action and gives the force's direction
        (:class:`~lifespan_tools.wrist.WristConfig` ``line_hz``; 0: from
        ``wrench_smooth_hz``). An ideal sensor places it per sample.
    :param envelope: the robot's safety envelope holds in the simulator
        (:mod:`~lifespan_sim.sim_envelope`): a command outside it moves nothing, a flange
        force over its limit stops the arm, and either ends the episode. On by default;
        a run made without it says so in its name (``lifespan_policy``).
    :param envelope_file: the envelope's YAML file ('' = the shipped
        ``config/safety_envelope.yaml``, hardware_node's default too).
    :param out_of_plane_as_solved: with ``loads_from='contacts'``, keep the contacts'
        friction along the plate normal and their height across its thickness as the
        solver gives them (a task sets False where those are the solver's artefact:
        :mod:`~lifespan_sim.contacts`).
    """

    tool: str = 'tool1'
    control_period_s: float = 0.25
    physics_hz: float = 240.0
    max_episode_steps: int = 20
    max_step_m: float = 0.03
    loads_from: str = 'contacts'
    wrench_noise: bool = False
    wrench_smooth_hz: float = 10.0
    wrench_line_hz: float = 0.0
    out_of_plane_as_solved: bool = True
    envelope: bool = True
    envelope_file: str = ''

    def __post_init__(self):
        if not (0.01 <= self.control_period_s <= 2.0):
            raise ValueError('control_period_s must lie in [0.01, 2] s')
        if not (60.0 <= self.physics_hz <= 2000.0):
            raise ValueError('physics_hz must lie in [60, 2000] Hz')
        if self.substeps < 1:
            raise ValueError('control_period_s * physics_hz must be >= 1')
        if not (1 <= self.max_episode_steps <= 10_000) or not (0 < self.max_step_m <= 0.2):
            raise ValueError('max_episode_steps in [1, 1e4] and max_step_m in (0, 0.2] m')
        if self.loads_from not in LOADS_FROM:
            raise ValueError('loads_from must be one of %s, got %r'
                             % (', '.join(LOADS_FROM), self.loads_from))
        if not isinstance(self.wrench_noise, bool):
            raise ValueError('wrench_noise must be true or false, got %r'
                             % (self.wrench_noise,))
        if not isinstance(self.envelope, bool):
            raise ValueError('envelope must be true or false, got %r' % (self.envelope,))
        if not isinstance(self.envelope_file, str) or (
                self.envelope_file and not os.path.isfile(self.envelope_file)):
            raise ValueError('envelope_file must be a safety envelope YAML file (or empty '
                             'for the shipped one), got %r' % (self.envelope_file,))
        if not isinstance(self.out_of_plane_as_solved, bool):
            raise ValueError('out_of_plane_as_solved must be true or false, got %r'
                             % (self.out_of_plane_as_solved,))
        if not (0.0 <= self.wrench_smooth_hz <= 250.0):
            raise ValueError('wrench_smooth_hz must lie in [0, 250] Hz (0: no low-pass)')
        if not (0.0 <= self.wrench_line_hz <= 250.0):
            raise ValueError('wrench_line_hz must lie in [0, 250] Hz (0: the wrench at '
                             'wrench_smooth_hz)')

    @property
    def substeps(self) -> int:
        """Return the number of physics substeps per control period."""
        return int(round(self.control_period_s * self.physics_hz))


def check_ranges(ranges: object) -> None:
    """
    Raise ValueError unless every field of a dataclass is a range (lo, hi), 0 < lo <= hi.

    Every randomized quantity (a mass, a friction coefficient, a spring factor) must be
    positive: a zero mass makes a pybullet body static, a zero friction makes the task
    impossible.
    """
    for f in fields(ranges):
        value = getattr(ranges, f.name)
        try:
            lo, hi = (float(v) for v in value)
        except (TypeError, ValueError):
            raise ValueError('%s must be a range (lo, hi), got %r' % (f.name, value)) from None
        if not (0 < lo <= hi < math.inf):
            raise ValueError('%s must be a range (lo, hi) with 0 < lo <= hi < inf, got %r'
                             % (f.name, value))


def draw(ranges: object, rng: np.random.Generator) -> dict:
    """Draw every field of a dataclass of ranges uniformly, in field order: {name: value}."""
    return {f.name: float(rng.uniform(*getattr(ranges, f.name))) for f in fields(ranges)}


def check_action(action, size: int) -> np.ndarray:
    """Return the action as ``size`` floats clipped to [-1, 1]; ValueError if malformed."""
    a = np.asarray(action, dtype=float).reshape(-1)
    if a.shape != (size,) or not np.all(np.isfinite(a)):
        raise ValueError('action must be %d finite numbers, got %r' % (size, action))
    return np.clip(a, -1.0, 1.0)


#: The tool's bounding box must stay this far above the floor (m) for the tool-floor pair
#: to stay filtered out: 1.5x Bullet's default contact breaking threshold of 0.02 m (its
#: ``gContactBreakingThreshold``), with a substep's travel (at most a few mm) to spare.
FLOOR_GUARD_M = 0.03
#: The robot's links that rest on the floor: the base and the shoulder, whose mesh dips
#: 1 mm into it. Their floor contact carries no force (0 N over every substep measured:
#: the base is fixed), so with the floor guard on it is filtered out for good.
ROBOT_ON_FLOOR_LINKS = (-1, 0)


def joint_targets(waypoints: List[np.ndarray], substeps: int, smooth: bool = False
                  ) -> List[np.ndarray]:
    """
    Return the joint targets of each substep, interpolated between the way-points.

    Substep k (1-based) is at f = k / substeps of the move (smoothstep 3f^2 - 2f^3 if
    ``smooth``), i.e. at f * (len(waypoints) - 1) along the way-points, linearly between
    the two around it; ``waypoints[0]`` is where the move starts and is not a target.
    """
    way = np.asarray(waypoints, dtype=float)
    n_way = len(way) - 1
    f = np.arange(1, substeps + 1) / substeps
    if smooth:
        f = 3.0 * f * f - 2.0 * f * f * f
    pos = f * n_way
    i = np.minimum(pos.astype(int), n_way - 1)
    return list(way[i] + (pos - i)[:, None] * (way[i + 1] - way[i]))


class ToolTaskEnv(gym.Env):
    """
    Base of the task environments: one DIRECT pybullet client, a floor, the UR5e and tool.

    :param tool: built-in tool id or tool YAML path (the FEA's file).
    :param physics_hz: physics rate; the control period is set by the subclass's config.
    :param render_mode: ``None`` or ``'rgb_array'`` (headless TinyRenderer).
    :param gui: open pybullet's GUI window instead of a DIRECT client (needs a display).
    """

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 4}
    #: Width and height of ``render()`` images, pixels.
    image_size = (320, 240)
    #: Camera (eye, target) of ``render()``, world m.
    camera: Tuple[Sequence[float], Sequence[float]] = ((0.25, -0.75, 0.7), (0.45, 0.0, 0.05))
    #: Ease each move in and out (zero velocity at the ends of the control period), so
    #: the tool does not hit what it already touches with a velocity step.
    smooth_moves = False
    #: Called with the substep index after every physics substep (e.g. to film), or None.
    substep_hook = None
    #: Filter the tool-floor pair out while the tool is far above the floor (see
    #: :meth:`_guard_floor`); False: always on (the reference of the tests). Read when
    #: the env is built.
    floor_guard = True
    #: The tool is broken (set with :meth:`UR5eWithTool.set_tool_broken`, e.g. by
    #: sim_node from a damage ledger): it touches nothing.
    tool_broken = False

    def __init__(self, tool: str, physics_hz: float, render_mode: Optional[str] = None,
                 gui: bool = False):
        self.render_mode = render_mode
        if gui and not os.environ.get('DISPLAY'):
            raise ValueError('gui=True needs a display (DISPLAY is not set)')
        with silent_stdout():
            self.client = c = BulletClient(
                connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        c.setGravity(0.0, 0.0, -9.81)
        c.setTimeStep(1.0 / physics_hz)
        self.floor = c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        self.tool = load_tool(tool)
        self.robot = UR5eWithTool(c, self.tool)
        self._floor_filtered = False
        if self.floor_guard:
            # Before the first physics step, once: a pair's contact manifolds, once made,
            # outlive the filter, and each filter call re-sorts Bullet's pairs (set at
            # every reset, equal seeds gave two different episodes in turn).
            for link in ROBOT_ON_FLOOR_LINKS:
                c.setCollisionFilterPair(self.robot.body, self.floor, link, -1, 0)
            self._filter_floor(True)
        self._dt = 1.0 / physics_hz
        self._time = 0.0
        self._steps = 0
        self._done = True
        self._command = np.zeros(6)
        self.history: List[LoadHistory] = []
        #: With ``loads_from='wrench'``: the contacts' own loads of each step (what the
        #: rebuilt ``history`` is compared with) and each step's per-sample flags.
        self.contact_history: List[LoadHistory] = []
        self.wrench_flags: List[np.ndarray] = []
        self._wrist: Optional[WristSensor] = None
        self._sensor_rng = np.random.default_rng(0x5E50)
        self._sim_envelope: Optional[SimEnvelope] = None
        #: why the safety envelope ended the last step (None: it did not)
        self.last_stop: Optional[EnvelopeStop] = None
        self.last_peak_force_n = 0.0

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Seed gymnasium's generator and, apart from it, the wrist sensor's noise."""
        super().reset(seed=seed)
        if seed is not None:
            self._sensor_rng = np.random.default_rng([int(seed), 0x5E50])

    def wrist(self) -> WristSensor:
        """Return the simulated wrist sensor (built at first use)."""
        if self._wrist is None:
            noise = SensorNoise() if self.config.wrench_noise else None
            self._wrist = WristSensor(
                Outline(self.tool.solid), self.robot.carried_mass(),
                self.robot.flange_to_tool(), self.wrist_config(noise), noise)
        return self._wrist

    def wrist_config(self, noise: Optional[SensorNoise]) -> WristConfig:
        """Return how this task rebuilds contacts from a sensor with ``noise`` (or none)."""
        cfg = self.config
        smooth = cfg.wrench_smooth_hz or None
        config = (noise.wrist_config(SENSOR_RATE_HZ, smooth, cfg.wrench_line_hz or None)
                  if noise is not None else WristConfig(smooth_hz=smooth))
        return replace(config, entry=self.task.wrist_entry)

    def move(self, waypoints: List[np.ndarray], substeps: int,
             before_substep=None) -> Tuple[LoadHistory, np.ndarray]:
        """
        Follow joint way-points over ``substeps`` physics steps, recording the contacts.

        ``waypoints[0]`` is the last commanded configuration (:attr:`_command`, not the
        measured one: restarting each period from the lagging measured joints made the
        joint targets jump back at every control step, and the tool hit what it pushed
        with a force spike there); joint targets are interpolated between way-points.
        ``before_substep`` (if given) is called before every physics step (e.g. springs).
        Returns the step's loads (one sample per substep) and the flange wrench (median
        over the substeps: pybullet's joint F/T sensor spikes on contact impacts,
        bullet3#4486).
        """
        recorder, wrenches = self.robot.recorder(self.config.out_of_plane_as_solved), []
        from_wrench = self.config.loads_from == 'wrench'
        start, times, rotations = self._time, [], []
        robot, step_simulation, guard = self.robot, self.client.stepSimulation, self._guard_floor
        monitor = self._sim_envelope.monitor if self._sim_envelope is not None else None
        if monitor is not None:
            monitor.begin(start)
        held = None                 # the joints the arm holds after a force stop
        for k, target in enumerate(joint_targets(waypoints, substeps, self.smooth_moves)):
            robot.hold(target if held is None else held)
            if before_substep is not None:
                before_substep()
            guard()
            step_simulation()
            self._time += self._dt
            robot.record_contacts(recorder, self._time)
            wrenches.append(robot.raw_flange_wrench())
            if from_wrench:
                times.append(self._time)
                rotations.append(self.robot.tool_pose()[1])
            if self.substep_hook is not None:
                self.substep_hook(k)
            if monitor is not None and held is None:
                why = monitor.read(self._time, self._time + self._dt, wrenches[-1])
                if why is not None:
                    self.last_stop = EnvelopeStop('protective stop: %s' % why, True,
                                                  self._time)
                    held = robot.joint_positions()      # stopL: the arm comes to rest
        self._command = np.array(waypoints[-1] if held is None else held, dtype=float)
        #: the largest flange |force| over the substeps (the step reply's peak_force_n)
        self.last_peak_force_n = float(np.max(np.linalg.norm(np.asarray(wrenches)[:, :3],
                                                             axis=1)))
        loads = recorder.history()
        if from_wrench:
            self.contact_history.append(loads)
            rebuilt = self.wrist().loads(start, np.asarray(times), np.asarray(wrenches),
                                         np.asarray(rotations))
            self.wrench_flags.append(rebuilt.flags)
            loads = rebuilt.history
        self.history.append(loads)
        return loads, np.median(np.asarray(wrenches), axis=0)

    def envelope_refuses(self, position: Sequence[float], rotation: np.ndarray) -> bool:
        """
        Check a step's Cartesian target against the envelope; True if it is refused.

        The move is from the tool's measured pose to ``position`` / ``rotation`` (the
        tool frame in the base frame) over one control period, as UrArm checks it before
        it sends anything; a refusal is :attr:`last_stop` and nothing moves.
        """
        if self._sim_envelope is None:
            return False
        pos, rot = self.robot.tool_pose()
        base = self.robot.base_position
        why = self._sim_envelope.check_command(
            tcp_pose(np.asarray(pos) - base, rot),
            tcp_pose(np.asarray(position, dtype=float) - base, rotation),
            self.config.control_period_s)
        if why:
            self.last_stop = EnvelopeStop('command refused: %s' % why, False, self._time)
        return bool(why)

    def stopped_step(self) -> Tuple[LoadHistory, np.ndarray]:
        """Record a step that did not move (a refused command): no loads, no wrench."""
        loads = LoadHistory.empty()
        self.history.append(loads)
        if self.config.loads_from == 'wrench':
            self.contact_history.append(loads)
            self.wrench_flags.append(np.zeros(0, dtype=int))
        self.last_peak_force_n = 0.0
        return loads, np.zeros(6)

    def finish_step(self, loads: LoadHistory, wrench: np.ndarray):
        """
        Count the step and return gymnasium's ``(obs, reward, terminated, truncated, info)``.

        The task's rules give the outcome, or its stop rule when the envelope ended the
        step (``info['envelope_stop']``, ``info['robot_fault']``; terminal, failed).
        """
        self._steps += 1
        obs = self._obs()
        info = {'loads': loads, 'ee_wrench': wrench, 'params': dict(self.params)}
        out = self.task.outcome(obs, self._steps)
        if self.last_stop is not None:
            info['envelope_stop'] = self.last_stop.reason
            info['robot_fault'] = self.last_stop.force
            out = self.task.stop_outcome(obs, self._steps)
        stopped = self.last_stop is not None
        self._done = out.success or out.truncated or stopped
        info['task_success'] = out.success
        return obs, out.reward, out.success or stopped, out.truncated, info

    def _guard_floor(self) -> None:
        """
        Keep the tool-floor collision pair filtered out only while the tool is far above.

        The floor is an infinite plane, so Bullet tests every convex piece of the tool
        against it at every substep (tens of pieces, most of a substep's cost) although
        the tool is held 4 cm or more above it in both tasks. The pair is filtered out when
        the env is built, before its first physics step, and enabled again, for the rest
        of the episode, as soon as the tool's bounding box comes within
        :data:`FLOOR_GUARD_M` of the floor (then filtered again at the next episode): below
        Bullet's contact breaking threshold (0.02 m) no contact point can exist while it
        is filtered, so no contact is lost (tested). The robot's own floor contact (base
        and shoulder, :data:`ROBOT_ON_FLOOR_LINKS`) carries no force and is filtered too.
        Not bit for bit: without these pairs' contact manifolds Bullet solves the other
        contacts in another order, so the last digits move.
        """
        if self._floor_filtered and self.robot.tool_lowest_z() < FLOOR_GUARD_M:
            self._filter_floor(False)

    def _filter_floor(self, filtered: bool) -> None:
        for link in self.robot.tool_links:
            self.client.setCollisionFilterPair(self.robot.body, self.floor, link, -1,
                                               0 if filtered else 1)
        self._floor_filtered = filtered

    def _begin_episode(self) -> None:
        """Zero the step counter, clock and history of a new episode."""
        if self.floor_guard and not self._floor_filtered:
            self._filter_floor(True)        # after an episode that came near the floor
        self._steps, self._time, self._done = 0, 0.0, False
        self.history, self.contact_history, self.wrench_flags = [], [], []
        self.last_stop = None
        if self.config.envelope and self._sim_envelope is None:
            # Around the orientation the episode starts in: the task's ready pose.
            self._sim_envelope = SimEnvelope.from_file(self.config.envelope_file,
                                                       self.robot.tool_pose()[1])
        if self.config.loads_from == 'wrench':
            self.wrist().begin_episode(self._sensor_rng)

    def _begin_step(self, action, size: int) -> np.ndarray:
        if self._done:
            raise RuntimeError('step() after the episode ended: call reset()')
        self.last_stop = None
        return check_action(action, size)

    def render(self):
        """Return an RGB image of the scene (headless TinyRenderer), or None."""
        if self.render_mode != 'rgb_array':
            return None
        c = self.client
        view = c.computeViewMatrix(list(self.camera[0]), list(self.camera[1]), [0, 0, 1])
        proj = c.computeProjectionMatrixFOV(50, self.image_size[0] / self.image_size[1],
                                            0.05, 5.0)
        w, h, rgb, _, _ = c.getCameraImage(*self.image_size, view, proj,
                                           renderer=c.ER_TINY_RENDERER)
        return np.asarray(rgb, dtype=np.uint8).reshape(h, w, 4)[:, :, :3]

    def load_history(self, window_s: float = 0.0) -> LoadHistory:
        """
        Return the episode's contact loads so far, as the FEA's input.

        :param window_s: 0 (default): one sample per physics substep. > 0: the loads
            averaged over windows of this length (:meth:`LoadHistory.window_average`),
            which removes the contact solver's substep-to-substep jitter that rainflow
            would otherwise count as stress cycles (see the package README).
        """
        return LoadHistory.concat(self.history).window_average(window_s)

    def close(self):
        """Disconnect (safe to call twice)."""
        if getattr(self, 'client', None) is not None:
            self.robot.close()
            self.client.disconnect()
            self.client = None
