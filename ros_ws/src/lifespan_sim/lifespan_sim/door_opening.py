"""
Door-Opening (paper: "Door-Opening Task"): press a lever handle down, then pull the door.

The door panel stands in the world x-z plane; its hinge is a vertical axis at its far (+x)
edge and it opens towards the robot (-y). A lever handle on its near face turns about the
panel's normal and holds a latch: the door stays shut until the handle is down by
``unlatch_rad``, and latches again if the handle comes back up while the door is shut.
Restoring torques (springs with damping) act on both; end stops limit the handle to 45 deg
and the door to 90 deg.

The tool plate stands in the world y-z plane (plate normal along world x, the flange
pointing +x), so pressing (-z) and pulling (-y) both lie in the plate's plane. The lever
points from its pivot towards the hinge and passes through a gap of the tool (the frame's
hole of Tool1/Tool2, the gap beside Tool3's stem). In the ready-to-open pose the lever
sits 1 mm from the face that presses it and from the face that pulls it
(``READY_POSES``). Tool4 has no such gap (``UNSUITED``); the paper uses Tool1 and Tool2.
As the door turns, the lever turns with it about z, so part of the pulling load leaves
the plate's plane (up to sin 30 deg of it, plus friction along the lever): the FEA
reports that share as ``out_of_plane_fraction`` and drops it (plane stress).

- action (3,): rotation about world x, translation along world y and z, in [-1, 1]^3
  times ``max_rot_rad`` and ``max_step_m``; moves are eased in and out;
- observation (5,): ee rotation about x from the ready pose (rad), ee y and z (world, m),
  handle angle (down > 0), door angle (open > 0), rad;
- reward: theta_door / theta_target (paper eq. OD_TASK_reward); success (terminated) at
  30 deg; T = 6 steps. With ``success_bonus`` (default), the success step's reward also
  counts the steps the episode no longer runs, (1 + T - t) theta_door / theta_target: the
  return of holding the door there to the end of the horizon. With the per-step reward
  alone, ending the episode forfeits the steps left, and SAC learnt to hold the door just
  short of the target (final angle median 0.46 rad against 0.52, 1-2% success after
  2,500 episodes, where random actions succeed 8% of the time). Neither the bonus nor
  ``success_extra`` is the paper's (its reward is theta_door / theta_target alone).
  ``success_extra`` (default 2) adds a constant to the success step's reward. Under the
  robot's safety envelope the door opens only by pressing the handle fully and then
  pulling at nearly full speed, and success at the last step earns the bonus of one
  step: without the extra, SAC held the door at 0.31-0.37 rad (its deterministic policy
  reached 0.50 of the 0.52 rad) and succeeded in 0 of 250 episodes in every window after
  the first 500 (Tool1, seed 7, both methods); with 2, the baseline succeeded in 203,
  241 and 224 of 250 (episodes 1,000-1,750). See docs/results/sim_studies, "The safety
  envelope". ``handle_reward`` (default 0: off; outside the paper too) adds that times
  the handle's progress to each step's reward: its angle over ``unlatch_rad`` (at most 1)
  while the door is shut, 1 once it is open. Under the envelope every way to the door
  goes through a full press first (a pull on the latched door is stopped), and the door's
  reward pays nothing for it: on seed 0 SAC learnt to keep still (never stopped, never
  opened in 2,000 episodes). With 0.5 it pressed the handle open and pulled gently
  (0.02-0.04 rad median, 3 successes in 2,500 episodes): not enough to be a default.
"""

from dataclasses import dataclass, field
import math
from typing import Optional, Tuple

import gymnasium as gym
from lifespan_sim.base import check_ranges, draw, TaskConfig, ToolTaskEnv
from lifespan_sim.tasks import DOOR_OPEN_RAD, DoorOpeningTask
import numpy as np

# Tool axes in the world at rotation 0 (columns): x = -world z, y = world y, z = world x.
PLATE_YZ = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])

#: Built-in tools: ((lever x, lever y) in the tool frame, m; tool rotation about world x).
READY_POSES = {
    'tool1': ((-0.035, 0.145), 0.0),
    'tool1_notched': ((-0.035, 0.145), 0.0),
    'tool2': ((-0.035, 0.153), 0.0),
    'tool2_notched': ((-0.035, 0.153), 0.0),
    'tool3': ((-0.017, 0.145), 0.0),
}
#: Why a built-in tool has no ready pose.
UNSUITED = {'tool4': 'its only gap (between the arms) has no face above the lever to press '
                     'it with, and turning the tool by 90 deg puts the wrist against the door'}


def rot_x(angle: float) -> np.ndarray:
    """Return the rotation matrix about world x."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ready_position(cfg: 'DoorOpeningConfig') -> np.ndarray:
    """Return the tool-frame origin (world) that puts the lever at the ready pose's place."""
    (tx, ty), angle = cfg.ready_pose
    # The lever's axis where it crosses the plate (x = plate_x, in the plate's plane).
    lever = np.array([cfg.plate_x_m, cfg.door_y_m - 0.01 - cfg.lever_standoff_m,
                      cfg.pivot_xz_m[1]])
    # The tool's x, y axes lie in the world y-z plane, so the origin keeps x = plate_x.
    return lever - rot_x(angle) @ PLATE_YZ @ np.array([tx, ty, 0.0])


@dataclass(frozen=True)
class DoorRandomization:
    """
    Per-episode domain randomization ranges (uniform).

    :param tool_friction: tool surface friction coefficient (smoothness of the print).
    :param spring_scale: factor on both restoring torques (door closer and handle spring).
    """

    tool_friction: Tuple[float, float] = (0.2, 0.4)
    spring_scale: Tuple[float, float] = (0.8, 1.2)

    def __post_init__(self):
        check_ranges(self)


DOOR_FIXED = DoorRandomization((0.3, 0.3), (1.0, 1.0))


@dataclass(frozen=True)
class DoorOpeningConfig(TaskConfig):
    """
    Scene and control parameters (SI units); see :class:`TaskConfig` for the common.

    ``lever_in_tool_m`` and ``ready_angle_rad`` give the ready-to-open pose for a tool
    that is not in ``READY_POSES`` (or override it).
    """

    tool: str = 'tool1'
    control_period_s: float = 0.5
    physics_hz: float = 240.0
    max_episode_steps: int = 6
    max_step_m: float = 0.06
    max_rot_rad: float = 0.3
    target_angle_rad: float = math.radians(30.0)
    door_y_m: float = 0.45
    hinge_x_m: float = 0.75
    door_width_m: float = 0.5
    pivot_xz_m: Tuple[float, float] = (0.32, 0.60)
    lever_length_m: float = 0.20
    lever_standoff_m: float = 0.10
    handle_stiffness_nm_rad: float = 3.0
    door_stiffness_nm_rad: float = 6.0
    unlatch_rad: float = 0.25
    plate_x_m: float = 0.50
    lever_in_tool_m: Optional[Tuple[float, float]] = None
    ready_angle_rad: Optional[float] = None
    success_bonus: bool = True
    success_extra: float = 2.0
    handle_reward: float = 0.0
    randomization: DoorRandomization = field(default_factory=DoorRandomization)

    def __post_init__(self):
        super().__post_init__()
        if not (0 < self.max_rot_rad <= 1.0) or not (0 < self.target_angle_rad < 1.5):
            raise ValueError('max_rot_rad in (0, 1] and target_angle_rad in (0, 1.5) rad')
        if not (0.0 <= self.success_extra <= 100.0):
            raise ValueError('success_extra must lie in [0, 100], got %r' % (self.success_extra,))
        if not (0.0 <= self.handle_reward <= 10.0):
            raise ValueError('handle_reward must lie in [0, 10], got %r' % (self.handle_reward,))
        if self.lever_in_tool_m is None and self.tool not in READY_POSES:
            why = UNSUITED.get(self.tool, 'it is not a built-in tool of this task')
            raise ValueError('no ready-to-open pose for tool %r (%s): give lever_in_tool_m '
                             '(and ready_angle_rad)' % (self.tool, why))

    @property
    def ready_pose(self) -> Tuple[Tuple[float, float], float]:
        """Return the lever's place in the tool frame and the tool's rotation, ready."""
        lever, angle = READY_POSES.get(self.tool, (None, 0.0))
        if self.lever_in_tool_m is not None:
            lever = tuple(self.lever_in_tool_m)
        if self.ready_angle_rad is not None:
            angle = self.ready_angle_rad
        return lever, angle


class DoorOpeningEnv(ToolTaskEnv):
    """The Door-Opening task as a gymnasium environment (see the module docstring)."""

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 2}
    camera = ((1.05, -0.2, 0.8), (0.45, 0.25, 0.55))
    smooth_moves = True
    #: Inverse-kinematics way-points per control period.
    waypoints = 6

    def __init__(self, config: DoorOpeningConfig = DoorOpeningConfig(),
                 render_mode: Optional[str] = None, gui: bool = False):
        super().__init__(config.tool, config.physics_hz, render_mode, gui)
        self.config = config
        self.task = DoorOpeningTask(config)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(5,), dtype=np.float32)
        self.door = self._build_door()
        self._ready_angle = config.ready_pose[1]
        self._angle = self._ready_angle
        self._pos = self._ready_position()
        rest = [1.2, -1.2, 1.6, -1.9, -1.57, 0.0]
        q = self.robot.ik(self._pos, self._rotation(self._angle), rest=rest)
        for _ in range(5):
            q = self.robot.ik(self._pos, self._rotation(self._angle), rest=list(q))
        self._set_latch(True)
        self.robot.reset_joints(q)
        self._q0 = q
        self._state = self.client.saveState()
        self._springs_scale = 1.0
        # The springs' per-substep calls, looked up once (as the robot's, robot.py).
        self._joint_states = self.client.getJointStates
        self._joint_motor = self.client.setJointMotorControl2
        self._torque_control = self.client.TORQUE_CONTROL
        self.params: dict = {}

    # -- scene --------------------------------------------------------------------------
    def _build_door(self) -> int:
        cfg, c = self.config, self.client
        half_w, half_h, half_t = cfg.door_width_m / 2, 0.4, 0.01
        px, pz = cfg.pivot_xz_m
        near_face = cfg.door_y_m - half_t
        length, standoff = cfg.lever_length_m, cfg.lever_standoff_m
        # Link 0: the panel, hinged at (hinge_x, door_y) about z, its box beside the hinge.
        # Link 1: the handle (stem along -y, lever along +x), pivoting about y.
        panel = c.createCollisionShape(c.GEOM_BOX, halfExtents=[half_w, half_t, half_h],
                                       collisionFramePosition=[-half_w, 0, half_h])
        panel_vis = c.createVisualShape(c.GEOM_BOX, halfExtents=[half_w, half_t, half_h],
                                        visualFramePosition=[-half_w, 0, half_h],
                                        rgbaColor=[0.75, 0.85, 0.95, 1])
        frames = {'collisionFramePositions': [[0, -standoff / 2, 0],
                                              [length / 2, -standoff, 0]],
                  'collisionFrameOrientations': [
                      c.getQuaternionFromEuler([math.pi / 2, 0, 0]),
                      c.getQuaternionFromEuler([0, math.pi / 2, 0])]}
        handle = c.createCollisionShapeArray(
            [c.GEOM_CYLINDER, c.GEOM_CAPSULE], radii=[0.008, 0.01],
            lengths=[standoff, length], **frames)
        handle_vis = c.createVisualShapeArray(
            [c.GEOM_CYLINDER, c.GEOM_CAPSULE], radii=[0.008, 0.01],
            lengths=[standoff, length], rgbaColors=[[0.6, 0.6, 0.6, 1]] * 2,
            visualFramePositions=frames['collisionFramePositions'],
            visualFrameOrientations=frames['collisionFrameOrientations'])
        body = c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1,
            basePosition=[cfg.hinge_x_m, cfg.door_y_m, 0.0],
            linkMasses=[3.0, 0.2],
            linkCollisionShapeIndices=[panel, handle],
            linkVisualShapeIndices=[panel_vis, handle_vis],
            linkPositions=[[0, 0, 0.01], [px - cfg.hinge_x_m, near_face - cfg.door_y_m,
                                          pz - 0.01]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[-half_w, 0, half_h], [length / 2, -standoff, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 1],
            linkJointTypes=[c.JOINT_REVOLUTE, c.JOINT_REVOLUTE],
            linkJointAxis=[[0, 0, 1], [0, 1, 0]])
        for j in (0, 1):
            c.setJointMotorControl2(body, j, c.VELOCITY_CONTROL, force=0.0)
        # End stops: the handle turns down up to 45 deg; the door's depends on the latch
        # (_set_latch: 0.3 deg while latched, 90 deg once open).
        c.changeDynamics(body, 1, jointLowerLimit=-0.01, jointUpperLimit=math.pi / 4)
        return body

    def _rotation(self, angle: float) -> np.ndarray:
        return rot_x(angle) @ PLATE_YZ

    def _ready_position(self) -> np.ndarray:
        return ready_position(self.config)

    def angles(self) -> Tuple[float, float]:
        """Return the (handle, door) angles, rad: handle down > 0, door open > 0."""
        door = self.client.getJointState(self.door, 0)[0]
        handle = self.client.getJointState(self.door, 1)[0]
        return handle, door

    def _springs(self) -> None:
        cfg, motor, torque = self.config, self._joint_motor, self._torque_control
        (door, dv, _, _), (handle, hv, _, _) = self._joint_states(self.door, [0, 1])
        k = self._springs_scale
        motor(self.door, 1, torque, force=float(
            -k * cfg.handle_stiffness_nm_rad * handle - 0.05 * hv))
        latched = self._latched
        if handle >= cfg.unlatch_rad:
            latched = False
        elif door < DOOR_OPEN_RAD:
            latched = True
        if latched != self._latched:
            self._set_latch(latched)
        motor(self.door, 0, torque, force=float(
            -k * cfg.door_stiffness_nm_rad * door - 0.5 * dv))

    def _set_latch(self, latched: bool) -> None:
        """Latched, the door's end stop is at 0.3 deg open (the bolt in the strike)."""
        self._latched = latched
        upper = DOOR_OPEN_RAD if latched else math.pi / 2
        self.client.changeDynamics(self.door, 0, jointLowerLimit=-0.01, jointUpperLimit=upper)

    # -- gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Restore the ready-to-open scene (no reload) and randomize."""
        super().reset(seed=seed)
        c, rng = self.client, self.np_random
        # As in Object-Moving: drop Bullet's persistent contact manifolds (restoreState
        # keeps them) by stepping once with the door out of reach, then restore again.
        c.restoreState(self._state)
        self._set_latch(False)
        c.resetJointState(self.door, 0, 1.5)
        c.stepSimulation()
        c.restoreState(self._state)
        dr = self.config.randomization
        self.params = draw(dr, rng)
        self.robot.set_tool_friction(self.params['tool_friction'])
        self._springs_scale = self.params['spring_scale']
        self.robot.reset_joints(self._q0)
        self._command = np.array(self._q0, dtype=float)
        for j in (0, 1):
            c.resetJointState(self.door, j, 0.0, 0.0)
        self._set_latch(True)
        self._angle, self._pos = self._ready_angle, self._ready_position()
        self._begin_episode()
        return self._obs(), {'params': dict(self.params)}

    def step(self, action):
        """Rotate and translate the tool by the action over one control period."""
        a = self._begin_step(action, 3)
        cfg = self.config
        ang0, pos0 = self._angle, self._pos.copy()
        self._angle = ang0 + a[0] * cfg.max_rot_rad
        self._pos = pos0 + np.array([0.0, a[1], a[2]]) * cfg.max_step_m
        if self.envelope_refuses(self._pos, self._rotation(self._angle)):
            self._angle, self._pos = ang0, pos0     # nothing sent: the arm stays
            loads, wrench = self.stopped_step()
        else:
            way = [self._command.copy()]
            for w in range(1, self.waypoints + 1):
                f = w / self.waypoints
                rot = self._rotation(ang0 + f * (self._angle - ang0))
                way.append(self.robot.ik(pos0 + f * (self._pos - pos0), rot,
                                         rest=list(way[-1])))
            loads, wrench = self.move(way, cfg.substeps, before_substep=self._springs)
        return self.finish_step(loads, wrench)

    def _obs(self) -> np.ndarray:
        pos, rot = self.robot.tool_pose()
        # Rotation about x: the angle of the tool's y axis in the world y-z plane.
        angle = math.atan2(rot[2, 1], rot[1, 1]) - self._ready_angle
        angle = (angle + math.pi) % (2 * math.pi) - math.pi
        handle, door = self.angles()
        return np.array([angle, pos[1], pos[2], handle, door], dtype=np.float32)
