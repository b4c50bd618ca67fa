"""
The ROS-free reset/step core of ``hardware_node``: Object-Moving on a real UR5e.

It mirrors :class:`~lifespan_sim.sim_service.SimService` (the same ``reset(seed)`` and
``step(action) -> StepReply``), with the sim's observation, reward and termination
(:class:`~lifespan_sim.object_moving.ObjectMovingEnv`): observation (ee - object,
object - goal) in the table plane, reward -(d_x + d_y + alpha d_ee), success within the
goal radius, T = 20.

- The TCP moves in the table plane at the tool's height, by ``action * max_step_m`` per
  control period, clipped to the task's workspace, through :class:`UrArm` (the safety
  envelope checks every move).
- The object is the red dot seen by the camera and mapped to the table by the calibrated
  homography. More than 3 frames in a row without it stops the arm and fails the step.
- Reset moves the tool up to ``clearance_z_m``, over to the start, and down, each leg
  within the envelope's speed. The seed is not used: the real world is not randomised.
- A stop, a refused command or a lost tracking fails the step and ends the episode: the
  execution is not counted, and nothing is unlocked (the operator resolves it, then calls
  reset).
- The hardware has no contact sensing on the tool: a step's ``loads`` are empty and its
  wrench is the TCP force (``getActualTCPForce``).
"""

from dataclasses import dataclass
import math
from typing import Tuple

from lifespan_sim.hardware.arm import RobotFault
from lifespan_sim.hardware.envelope import EnvelopeError
from lifespan_sim.hardware.perception import red_dot, Tracking
from lifespan_sim.sim_service import step_problem, StepReply
from lifespan_tools.history import LoadHistory
import numpy as np


@dataclass(frozen=True)
class HardwareObjectMovingConfig:
    """Object-Moving on the real robot (base frame, SI units; sim defaults)."""

    control_period_s: float = 0.25
    max_episode_steps: int = 20
    max_step_m: float = 0.03
    alpha_dis: float = 0.5
    goal_xy_m: Tuple[float, float] = (0.64, 0.02)
    goal_radius_m: float = 0.05
    start_xy_m: Tuple[float, float] = (0.16, 0.0)
    workspace_low_m: Tuple[float, float] = (0.10, -0.35)
    workspace_high_m: Tuple[float, float] = (0.75, 0.35)
    tool_z_m: float = 0.03
    clearance_z_m: float = 0.15
    tool_rotvec: Tuple[float, float, float] = (math.pi, 0.0, 0.0)
    max_lost_frames: int = 3

    def __post_init__(self):
        if not (0 < self.control_period_s <= 5 and self.max_episode_steps >= 1
                and 0 < self.max_step_m <= 0.1 and self.clearance_z_m > self.tool_z_m):
            raise ValueError('control_period_s in (0, 5], max_episode_steps >= 1, '
                             'max_step_m in (0, 0.1], clearance_z_m > tool_z_m')


class HardwareService:
    """
    Object-Moving through a :class:`UrArm` and a camera (see the module docstring).

    :param arm: the checked arm.
    :param camera: a source with ``read() -> (BGR image, stamp)``.
    :param plane: the calibrated :class:`TablePlane`.
    """

    def __init__(self, arm, camera, plane, config: HardwareObjectMovingConfig =
                 HardwareObjectMovingConfig()):
        self.arm, self.camera, self.plane, self.config = arm, camera, plane, config
        self.goal = np.asarray(config.goal_xy_m, dtype=float)
        self._ready, self._steps = False, 0
        self.tracking = Tracking(config.max_lost_frames)

    @property
    def action_size(self) -> int:
        """Length of a valid action."""
        return 2

    def _pose(self, xy, z) -> list:
        return [float(xy[0]), float(xy[1]), float(z)] + [float(v) for v in self.config.tool_rotvec]

    def _object(self) -> np.ndarray:
        """Return the object's table position; RobotFault (arm stopped) if tracking is lost."""
        for _ in range(self.config.max_lost_frames + 1):
            image, _ = self.camera.read()
            found = red_dot(image)
            self.tracking.update(found)
            if found is not None:
                return np.asarray(self.plane.to_table(*found))
        self.arm.stop()
        raise RobotFault('object tracking lost for more than %d frames: the arm was stopped'
                         % self.config.max_lost_frames)

    def _obs(self):
        pose, wrench = self.arm.state()
        obj = self._object()
        return np.concatenate([pose[:2] - obj, obj - self.goal]).astype(np.float32), wrench

    def reset(self, seed: int = -1):
        """Move to the start pose: ``(success, message, observation)`` (seed unused)."""
        cfg = self.config
        self._ready, self._steps = False, 0
        try:
            self.arm.check_stops()
            pose, _ = self.arm.state()
            self.arm.travel(self._pose(pose[:2], cfg.clearance_z_m))
            self.arm.travel(self._pose(cfg.start_xy_m, cfg.clearance_z_m))
            self.arm.travel(self._pose(cfg.start_xy_m, cfg.tool_z_m))
            obs, _ = self._obs()
        except (RobotFault, EnvelopeError) as exc:
            return False, 'reset failed: %s' % exc, []
        self._ready = True
        return True, '', [float(v) for v in obs]

    def step(self, action) -> StepReply:
        """Move by one action for one control period; misuse or a fault: success=False."""
        a = list(action)
        problem = step_problem(self._ready, a, self.action_size)
        if problem:
            return StepReply(False, problem)
        cfg = self.config
        try:
            pose, _ = self.arm.state()
            xy = np.clip(pose[:2] + np.clip(a, -1.0, 1.0) * cfg.max_step_m,
                         cfg.workspace_low_m, cfg.workspace_high_m)
            self.arm.move_to(self._pose(xy, cfg.tool_z_m), cfg.control_period_s)
            obs, wrench = self._obs()
        except (RobotFault, EnvelopeError) as exc:
            self._ready = False
            return StepReply(False, 'step failed, the episode ended (not counted): %s' % exc)
        self._steps += 1
        d_goal = np.abs(obs[2:])
        reward = -float(d_goal[0] + d_goal[1] + cfg.alpha_dis * np.linalg.norm(obs[:2]))
        success = bool(np.linalg.norm(obs[2:]) <= cfg.goal_radius_m)
        truncated = (not success) and self._steps >= cfg.max_episode_steps
        if success or truncated:
            self._ready = False
        return StepReply(True, '', [float(v) for v in obs], reward, success, bool(truncated),
                         success, LoadHistory.empty(), [float(v) for v in wrench])

    def joint_positions(self) -> np.ndarray:
        """Return the arm's joint angles (rad)."""
        return self.arm.joints()

    def close(self) -> None:
        """Stop the arm (servoStop, stopScript)."""
        self.arm.stop()
