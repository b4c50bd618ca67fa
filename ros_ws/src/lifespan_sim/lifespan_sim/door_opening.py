"""
Door-Opening (paper: "Door-Opening Task"): press a lever handle down, then pull the door.

DRAFT. The scene works: latch, springs, and a lever that passes through the tool's hole.
A scripted press and then pull-and-lift reaches 30 deg. But once the door has turned by
0.3-0.4 rad, the lever (which turns with the door about z) wedges in the hole of the
straight-pulling plate: contact forces jump to about 500 N and one episode uses up the
tool (RUL < 1). The pull needs to follow the handle's arc, or the scene needs changing,
before these loads mean anything. It is not registered as a gymnasium id and sim_node
does not offer it.

The door panel stands in the world x-z plane; its hinge is a vertical axis at its far edge
and it opens towards the robot (-y). A lever handle on its near face turns about the
panel's normal (y) and holds a latch: the door stays shut until the handle is down by
``unlatch_rad``. Restoring torques act on both (springs). The tool plate stands in the
world y-z plane (its normal along world x), the lever passing through the hole of a frame
tool (Tool1, Tool2). Pressing (-z) and pulling (-y) then both lie in the plate's plane.

- action (3,): rotation about x, translation along y and z, in [-1, 1]^3 times
  ``max_rot_rad`` / ``max_step_m``;
- observation (5,): ee rotation angle about x, ee y, ee z, handle angle, door angle;
- reward: theta_door / theta_target (paper eq. OD_TASK_reward); success at 30 deg; T = 6.
"""

from dataclasses import dataclass
import math
from typing import Optional, Tuple

import gymnasium as gym
from lifespan_fea.tool import load_tool
from lifespan_sim.object_moving import samples_to_history
from lifespan_sim.robot import UR5eWithTool
import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

# Tool axes in the world at ee angle 0: x = -world z, y = world y, z = world x.
PLATE_YZ = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])


def rot_x(angle: float) -> np.ndarray:
    """Return the rotation matrix about world x."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass(frozen=True)
class DoorOpeningConfig:
    """Scene and control parameters (SI units)."""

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
    lever_length_m: float = 0.12
    lever_standoff_m: float = 0.07
    handle_stiffness_nm_rad: float = 1.0
    door_stiffness_nm_rad: float = 3.0
    unlatch_rad: float = 0.35
    plate_x_m: float = 0.40
    lever_in_tool_m: Tuple[float, float] = (-0.030, 0.140)

    def __post_init__(self):
        if not (0.01 <= self.control_period_s <= 2.0) or not (60 <= self.physics_hz <= 2000):
            raise ValueError('control_period_s in [0.01, 2] s and physics_hz in [60, 2000]')

    @property
    def substeps(self) -> int:
        """Return the number of physics substeps per control period."""
        return int(round(self.control_period_s * self.physics_hz))


class DoorOpeningEnv(gym.Env):
    """The Door-Opening task as a gymnasium environment (see the module docstring)."""

    metadata = {'render_modes': ['rgb_array'], 'render_fps': 2}

    def __init__(self, config: DoorOpeningConfig = DoorOpeningConfig(),
                 render_mode: Optional[str] = None):
        self.config = cfg = config
        self.render_mode = render_mode
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(5,), dtype=np.float32)
        self.client = c = BulletClient(connection_mode=pybullet.DIRECT)
        c.setGravity(0.0, 0.0, -9.81)
        c.setTimeStep(1.0 / cfg.physics_hz)
        c.createMultiBody(0, c.createCollisionShape(c.GEOM_PLANE))
        self.door = self._build_door()
        self.tool = load_tool(cfg.tool)
        self.robot = UR5eWithTool(c, self.tool)
        self._angle = 0.0
        self._pos = self._ready_position()
        q = self.robot.ik(self._pos, PLATE_YZ, rest=[1.2, -1.2, 1.6, -1.9, -1.57, 0.0])
        for _ in range(5):
            q = self.robot.ik(self._pos, PLATE_YZ, rest=list(q))
        self.robot.reset_joints(q)
        self._q0 = q
        self._state = c.saveState()
        self._steps, self._time, self._done = 0, 0.0, True
        self.history: list = []

    def _build_door(self) -> int:
        cfg, c = self.config, self.client
        half_w, half_h, half_t = cfg.door_width_m / 2, 0.4, 0.01
        panel = c.createCollisionShape(c.GEOM_BOX, halfExtents=[half_w, half_t, half_h])
        lever = c.createCollisionShape(c.GEOM_CAPSULE, radius=0.01,
                                       height=cfg.lever_length_m)
        stem = c.createCollisionShape(c.GEOM_CYLINDER, radius=0.008,
                                      height=cfg.lever_standoff_m)
        px, pz = cfg.pivot_xz_m
        near_face = cfg.door_y_m - half_t
        # Link 0: the panel, hinged at (hinge_x, door_y) about z; its frame at the hinge.
        # Link 1: the handle, pivoting about y at the pivot on the panel's near face.
        handle_shape = c.createCollisionShapeArray(
            [c.GEOM_CYLINDER, c.GEOM_CAPSULE], radii=[0.008, 0.01],
            lengths=[cfg.lever_standoff_m, cfg.lever_length_m],
            collisionFramePositions=[[0, -cfg.lever_standoff_m / 2, 0],
                                     [cfg.lever_length_m / 2, -cfg.lever_standoff_m, 0]],
            collisionFrameOrientations=[c.getQuaternionFromEuler([math.pi / 2, 0, 0]),
                                        c.getQuaternionFromEuler([0, math.pi / 2, 0])])
        del lever, stem
        body = c.createMultiBody(
            baseMass=0, baseCollisionShapeIndex=-1,
            basePosition=[cfg.hinge_x_m, cfg.door_y_m, 0.0],
            linkMasses=[3.0, 0.2],
            linkCollisionShapeIndices=[panel, handle_shape],
            linkVisualShapeIndices=[-1, -1],
            linkPositions=[[0, 0, 0.01], [px - cfg.hinge_x_m, near_face - cfg.door_y_m,
                                          pz - 0.01]],
            linkOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkInertialFramePositions=[[-half_w, 0, half_h],
                                        [cfg.lever_length_m / 2, -cfg.lever_standoff_m, 0]],
            linkInertialFrameOrientations=[[0, 0, 0, 1], [0, 0, 0, 1]],
            linkParentIndices=[0, 1],
            linkJointTypes=[c.JOINT_REVOLUTE, c.JOINT_REVOLUTE],
            linkJointAxis=[[0, 0, 1], [0, 1, 0]])
        # The panel's collision box sits beside the hinge (its centre at -half_w in x).
        c.resetBasePositionAndOrientation(body, [cfg.hinge_x_m, cfg.door_y_m, 0.0],
                                          [0, 0, 0, 1])
        for j in (0, 1):
            c.setJointMotorControl2(body, j, c.VELOCITY_CONTROL, force=0.0)
        return body

    def _ready_position(self) -> np.ndarray:
        """Tool-frame origin that puts the lever at ``lever_in_tool_m`` (tool x, y)."""
        cfg = self.config
        lever_y = cfg.door_y_m - 0.01 - cfg.lever_standoff_m
        lever_z = cfg.pivot_xz_m[1]
        tx, ty = cfg.lever_in_tool_m
        # tool x = -world z, tool y = world y (at ee angle 0).
        return np.array([cfg.plate_x_m, lever_y - ty, lever_z + tx])

    def angles(self) -> Tuple[float, float]:
        """Return the (handle, door) angles, rad: handle down > 0, door open > 0."""
        door = self.client.getJointState(self.door, 0)[0]
        handle = self.client.getJointState(self.door, 1)[0]
        return handle, door

    def _springs(self) -> None:
        cfg, c = self.config, self.client
        handle, door = self.angles()
        hv = c.getJointState(self.door, 1)[1]
        c.setJointMotorControl2(self.door, 1, c.TORQUE_CONTROL,
                                force=float(-cfg.handle_stiffness_nm_rad * handle - 0.05 * hv))
        if handle < cfg.unlatch_rad and door < 0.02:
            c.setJointMotorControl2(self.door, 0, c.POSITION_CONTROL, targetPosition=0.0,
                                    force=500.0)
        else:
            dv = c.getJointState(self.door, 0)[1]
            c.setJointMotorControl2(self.door, 0, c.VELOCITY_CONTROL, force=0.0)
            c.setJointMotorControl2(self.door, 0, c.TORQUE_CONTROL,
                                    force=float(-cfg.door_stiffness_nm_rad * door - 0.5 * dv))

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Restore the ready-to-open scene (no reload)."""
        super().reset(seed=seed)
        c = self.client
        c.restoreState(self._state)
        self.robot.reset_joints(self._q0)
        for j in (0, 1):
            c.resetJointState(self.door, j, 0.0)
        self.robot.set_tool_friction(float(self.np_random.uniform(0.2, 0.4)))
        self._angle, self._pos = 0.0, self._ready_position()
        self._steps, self._time, self._done = 0, 0.0, False
        self.history = []
        return self._obs(), {}

    def step(self, action):
        """Rotate/translate the tool by the action over one control period."""
        if self._done:
            raise RuntimeError('step() after the episode ended: call reset()')
        a = np.asarray(action, dtype=float).reshape(-1)
        if a.shape != (3,) or not np.all(np.isfinite(a)):
            raise ValueError('action must be 3 finite numbers, got %r' % (action,))
        a = np.clip(a, -1.0, 1.0)
        cfg, c = self.config, self.client
        ang0, pos0 = self._angle, self._pos.copy()
        self._angle = ang0 + a[0] * cfg.max_rot_rad
        self._pos = pos0 + np.array([0.0, a[1], a[2]]) * cfg.max_step_m
        n_way = 6
        way = [self.robot.joint_positions()]
        for w in range(1, n_way + 1):
            f = w / n_way
            rot = rot_x(ang0 + f * (self._angle - ang0)) @ PLATE_YZ
            way.append(self.robot.ik(pos0 + f * (self._pos - pos0), rot, rest=list(way[-1])))
        loads = []
        for k in range(cfg.substeps):
            pos = (k + 1) / cfg.substeps * n_way
            i = min(int(pos), n_way - 1)
            self.robot.hold(way[i] + (pos - i) * (way[i + 1] - way[i]))
            self._springs()
            c.stepSimulation()
            self._time += 1.0 / cfg.physics_hz
            loads.append(self.robot.contacts(self._time))
        self.history.extend(loads)
        self._steps += 1
        _, door = self.angles()
        success = door >= cfg.target_angle_rad
        truncated = (not success) and self._steps >= cfg.max_episode_steps
        self._done = success or truncated
        info = {'loads': [s.as_dict() for s in loads], 'task_success': bool(success),
                'ee_wrench': self.robot.flange_wrench()}
        return self._obs(), float(door / cfg.target_angle_rad), bool(success), \
            bool(truncated), info

    def _obs(self) -> np.ndarray:
        pos, rot = self.robot.tool_pose()
        # Rotation about x relative to the ready pose: angle of the tool's y axis in y-z.
        angle = math.atan2(rot[2, 1], rot[1, 1])
        handle, door = self.angles()
        return np.array([angle, pos[1], pos[2], handle, door], dtype=np.float32)

    def load_history(self):
        """Return the episode's contact loads so far, as the FEA's input."""
        return samples_to_history(self.history)

    def close(self):
        """Disconnect (safe to call twice)."""
        if getattr(self, 'client', None) is not None:
            self.robot.close()
            self.client.disconnect()
            self.client = None
