"""
Object-Moving (paper: "Object-Moving Task"): push a 2 kg cylinder into a goal zone.

The tool plate is horizontal at the cylinder's mid-height (flange pointing down), so the
push forces lie in the plate's plane. The end-effector (the tool frame) moves in the XY
plane at a fixed height: each action is a bounded XY displacement of the Cartesian target,
followed through inverse kinematics and joint position control during the control period.

- action (2,): displacement in [-1, 1]^2, times ``max_step_m``;
- observation (4,): ee - object (x, y) and object - goal (x, y), m;
- reward: -(d_x + d_y + alpha_dis * d_ee) (paper eq. PD_TASK_reward);
- success (terminated): the object's centre inside the goal zone; T = 20 steps.

Every physics substep the tool's contacts are recorded in the tool frame (the FEA's input)
and returned in ``info['loads']`` (a :class:`~lifespan_tools.history.LoadHistory`, one sample
per substep); so is
the flange wrench of the step (``info['ee_wrench']``, fx fy fz mx my mz).
"""

from dataclasses import dataclass, field
from typing import Optional, Tuple

import gymnasium as gym
from lifespan_sim.base import check_ranges, draw, TaskConfig, ToolTaskEnv
from lifespan_sim.robot import DOWN_FORWARD
from lifespan_sim.tasks import ObjectMovingTask
import numpy as np


@dataclass(frozen=True)
class Randomization:
    """
    Per-episode domain randomization ranges (uniform), as in the paper.

    :param tool_friction: tool surface friction coefficient (smoothness of the print).
    :param floor_friction: carpet friction coefficient against the object.
    :param object_mass_kg: mass of the cylinder.
    """

    tool_friction: Tuple[float, float] = (0.2, 0.4)
    floor_friction: Tuple[float, float] = (0.4, 0.6)
    object_mass_kg: Tuple[float, float] = (1.8, 2.2)

    def __post_init__(self):
        check_ranges(self)


FIXED = Randomization((0.3, 0.3), (0.5, 0.5), (2.0, 2.0))


@dataclass(frozen=True)
class ObjectMovingConfig(TaskConfig):
    """
    Scene and control parameters (SI units); see :class:`TaskConfig` for the common.

    ``out_of_plane_as_solved`` is False here: the tool pushes the object's side with the
    plate's edge (contact normals in the plate to within 0.005); the friction along the
    plate normal follows the object's vertical chatter in the solver (9 mm/s), and the
    contact points' height across the edge is the solver's split, not the task.
    """

    alpha_dis: float = 0.5
    object_radius_m: float = 0.06
    object_height_m: float = 0.10
    goal_xy_m: Tuple[float, float] = (0.64, 0.02)
    goal_radius_m: float = 0.05
    object_start_low_m: Tuple[float, float] = (0.42, -0.03)
    object_start_high_m: Tuple[float, float] = (0.46, 0.03)
    ee_start_xy_m: Tuple[float, float] = (0.16, 0.0)
    workspace_low_m: Tuple[float, float] = (0.10, -0.35)
    workspace_high_m: Tuple[float, float] = (0.75, 0.35)
    obstacles: Tuple[Tuple[float, float, float, float], ...] = ((0.52, -0.16, 0.05, 0.05),)
    randomization: Randomization = field(default_factory=Randomization)
    out_of_plane_as_solved: bool = False


class ObjectMovingEnv(ToolTaskEnv):
    """The Object-Moving task as a gymnasium environment (see the module docstring)."""

    #: Inverse-kinematics way-points per control period.
    waypoints = 4

    def __init__(self, config: ObjectMovingConfig = ObjectMovingConfig(),
                 render_mode: Optional[str] = None, gui: bool = False):
        super().__init__(config.tool, config.physics_hz, render_mode, gui)
        self.config = config
        self.task = ObjectMovingTask(config)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(4,), dtype=np.float32)
        c = self.client
        h, r = config.object_height_m, config.object_radius_m
        self.object = c.createMultiBody(
            2.0, c.createCollisionShape(c.GEOM_CYLINDER, radius=r, height=h),
            c.createVisualShape(c.GEOM_CYLINDER, radius=r, length=h,
                                rgbaColor=[0.1, 0.3, 0.8, 1]),
            basePosition=[0.45, 0.0, h / 2])
        c.changeDynamics(self.object, -1, lateralFriction=1.0, rollingFriction=0.0,
                         spinningFriction=0.0)
        for x, y, hx, hy in config.obstacles:
            c.createMultiBody(0, c.createCollisionShape(c.GEOM_BOX, halfExtents=[hx, hy, 0.06]),
                              c.createVisualShape(c.GEOM_BOX, halfExtents=[hx, hy, 0.06],
                                                  rgbaColor=[0.4, 0.4, 0.4, 1]),
                              basePosition=[x, y, 0.06])
        c.createMultiBody(0, -1, c.createVisualShape(
            c.GEOM_CYLINDER, radius=config.goal_radius_m, length=0.002,
            rgbaColor=[0.1, 0.8, 0.2, 0.6]), basePosition=[*config.goal_xy_m, 0.001])
        self.plate_z = h / 2
        start = [*config.ee_start_xy_m, self.plate_z]
        q = self.robot.ik(start, rest=[0.0, -1.8, -2.1, 2.4, -1.57, 0.0])
        for _ in range(3):
            q = self.robot.ik(start, rest=list(q))
        self.robot.reset_joints(q)
        self._q0 = q
        self._state = c.saveState()
        self._target = np.array(config.ee_start_xy_m, dtype=float)
        self.goal = np.array(config.goal_xy_m, dtype=float)
        self.params: dict = {}

    # -- gymnasium API ------------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """Restore the saved scene (no reload), randomize, and place the object."""
        super().reset(seed=seed)
        c, cfg, rng = self.client, self.config, self.np_random
        # restoreState does not clear Bullet's persistent contact manifolds, which carry
        # warm-start data from the last episode: lift the object clear of everything for
        # one substep so they are dropped, then restore again. Equal seeds then give equal
        # trajectories whatever ran before.
        c.restoreState(self._state)
        c.resetBasePositionAndOrientation(self.object, [0.0, 0.0, 10.0], [0, 0, 0, 1])
        c.stepSimulation()
        c.restoreState(self._state)
        dr = cfg.randomization
        self.params = draw(dr, rng)
        self.robot.set_tool_friction(self.params['tool_friction'])
        c.changeDynamics(self.floor, -1, lateralFriction=self.params['floor_friction'])
        c.changeDynamics(self.object, -1, mass=self.params['object_mass_kg'])
        xy = rng.uniform(cfg.object_start_low_m, cfg.object_start_high_m)
        c.resetBasePositionAndOrientation(self.object, [xy[0], xy[1], cfg.object_height_m / 2],
                                          [0, 0, 0, 1])
        c.resetBaseVelocity(self.object, [0, 0, 0], [0, 0, 0])
        self.robot.reset_joints(self._q0)
        self._command = np.array(self._q0, dtype=float)
        self._target = np.array(cfg.ee_start_xy_m, dtype=float)
        self._begin_episode()
        return self._obs(), {'params': dict(self.params)}

    def step(self, action):
        """Move the target by the action, simulate one control period, record contacts."""
        a = self._begin_step(action, 2)
        cfg = self.config
        start = self._target.copy()
        self._target = np.clip(start + a * cfg.max_step_m, cfg.workspace_low_m,
                               cfg.workspace_high_m)
        # Inverse kinematics at a few way-points of the straight Cartesian segment, joint
        # targets interpolated between them (IK at every substep would cost most of the
        # step for a 3 cm move).
        if self.envelope_refuses([*self._target, self.plate_z], DOWN_FORWARD):
            self._target = start                    # nothing sent: the arm stays
            loads, wrench = self.stopped_step()
        else:
            n_way = max(1, min(cfg.substeps, self.waypoints))
            way = [self._command.copy()]
            for w in range(1, n_way + 1):
                xy = start + (w / n_way) * (self._target - start)
                way.append(self.robot.ik([xy[0], xy[1], self.plate_z], rest=list(way[-1])))
            loads, wrench = self.move(way, cfg.substeps)
        return self.finish_step(loads, wrench)

    # -- helpers ------------------------------------------------------------------------
    def object_xy(self) -> np.ndarray:
        """Return the object centre (x, y), m."""
        return np.array(self.client.getBasePositionAndOrientation(self.object)[0][:2])

    def ee_xy(self) -> np.ndarray:
        """Return the tool-frame origin (x, y), m."""
        return self.robot.tool_pose()[0][:2]

    def _obs(self) -> np.ndarray:
        obj = self.object_xy()
        return np.concatenate([self.ee_xy() - obj, obj - self.goal]).astype(np.float32)
