"""
The tasks' rules, once, for the pybullet envs and the real robot.

A :class:`Task` holds what makes a task the task, whatever moves the tool: the sizes of
its action and observation, the reward, success and truncation of a step, the start region
a reset must reach, and the task measure reported per episode. The pybullet envs
(:mod:`lifespan_sim.object_moving`, :mod:`lifespan_sim.door_opening`) and the hardware
services (:mod:`lifespan_sim.hardware.service`, :mod:`lifespan_sim.hardware.door`) both
call it, so a policy sees the same numbers from both (panda-gym's split of
``RobotTaskEnv(robot, task)`` is the model). :data:`TASKS` is the one registry: a task is
one module (its config, env and :class:`Task`) and one :func:`register` call of its
:class:`TaskSpec`, which every table of the graph is read from (sim_node's state topic,
hardware_node's task side, the report's label, the contact frame's camera, the grid's
paper figures). This module imports no env: a spec names its config and env as
``'module:Name'``, imported on use, so there is no import cycle.
"""

from dataclasses import dataclass, field
import importlib
from typing import Callable, Dict, Mapping, Optional, Tuple, Union

import numpy as np


#: How far (rad) the door can close beyond shut: its end stop (-0.01 rad) twice over.
DOOR_BELOW_RAD = 0.02
#: The door is open (its latch free) beyond this angle: the latched end stop (0.3 deg).
DOOR_OPEN_RAD = 0.005


@dataclass(frozen=True)
class Outcome:
    """One step's result under a task's rules."""

    reward: float
    success: bool
    truncated: bool


class Task:
    """The rules of one task over its config (a :class:`lifespan_sim.base.TaskConfig`)."""

    name = ''
    action_size = 0
    observation_size = 0
    #: the name (with its unit) of the per-episode task measure.
    measure_name = ''
    #: the paper's credit-assignment decay gamma_b for this task (its table).
    gamma_b = 0.95
    #: whether the critic bootstraps at the time limit (see lifespan_policy.train). The
    #: paper's episode ends at T and neither task's observation has the time, so neither
    #: task bootstraps it.
    time_limit_bootstrap = False
    #: SAC options beyond SB3's defaults for this task (see lifespan_policy.train).
    sac_options: Dict = {}
    #: config fields sim_node offers as parameters: name -> (low, high, description).
    node_parameters: Dict[str, Tuple[float, float, str]] = {}
    #: how the wrist's rebuild picks one of a line's entries (WristConfig.entry).
    wrist_entry = 'hint'

    def __init__(self, config):
        self.config = config

    def outcome(self, obs: np.ndarray, steps: int) -> Outcome:
        """Return reward, success and truncation of the step that ended at ``obs``."""
        raise NotImplementedError

    @staticmethod
    def measure(obs) -> float:
        """Return the task measure of an observation."""
        raise NotImplementedError

    def start_problem(self, obs) -> str:
        """Return why ``obs`` is not a valid start of an execution, or ''."""
        return ''

    def state(self, obs) -> Tuple[float, ...]:
        """Return the values of the task's state topic (:class:`TaskState`) at ``obs``."""
        raise NotImplementedError

    def success_threshold(self) -> Tuple[str, float]:
        """Return (what, value) of the task measure at which an episode succeeds."""
        raise NotImplementedError

    def step_reward_bound(self) -> float:
        """Return B > 0: a step that does not end an episode earns between -B and B."""
        raise NotImplementedError

    def step_reward_range(self) -> Tuple[float, float]:
        """Return (lo, hi): a step that does not end an episode earns within [lo, hi]."""
        bound = self.step_reward_bound()
        return -bound, bound

    def stop_outcome(self, obs, steps: int) -> Outcome:
        """
        Return the outcome of a step the safety envelope stopped (lifespan_sim.sim_envelope).

        ``obs`` is where the arm stopped (this rule does not use it; Object-Moving's does).

        A failed execution, terminal, with the task reward T lo - (t - 1) hi - (hi - lo) at
        step t, where a step that does not end an episode earns within [lo, hi]
        (:meth:`step_reward_range`). Every completed episode returns at least T lo (a
        success step earns more, never less) and the t - 1 steps before a stop at most
        (t - 1) hi, so a stopped execution returns at most T lo - (hi - lo): less than any
        completed one, for every method (the life reward is paid on success only). It is
        the least penalty with that property, so that a stop early in an episode (the
        door: about -1 at the first step) does not outweigh what the task pays; a fixed
        -2 T B (-12 on the door) left SAC opening the door 0.24 rad of its 0.52 in six
        steps, never to the target (the sim README, "The safety envelope").
        """
        lo, hi = self.step_reward_range()
        T = self.config.max_episode_steps
        return Outcome(float(T * lo - (steps - 1) * hi - (hi - lo)), False, False)


class ObjectMovingTask(Task):
    """
    Object-Moving: obs = (ee - object, object - goal) in the table plane, m.

    Reward -(d_x + d_y + alpha_dis d_ee) (paper eq. PD_TASK_reward); success with the
    object's centre within ``goal_radius_m``; truncated at T steps.
    """

    name = 'object_moving'
    action_size, observation_size = 2, 4
    measure_name = 'goal_distance_m'
    node_parameters = {'goal_radius_m': (
        0.005, 0.5, 'success when the object centre is this close to the goal (m)')}
    #: the object comes from outside the tool (its 0.12 m diameter fits no tool's
    #: opening), so a contact is the first entry of its line on the exterior ring.
    wrist_entry = 'outer'

    def outcome(self, obs, steps: int) -> Outcome:
        cfg = self.config
        d_goal = np.abs(obs[2:])
        d_ee = float(np.linalg.norm(obs[:2]))
        reward = -float(d_goal[0] + d_goal[1] + cfg.alpha_dis * d_ee)
        success = bool(np.linalg.norm(obs[2:]) <= cfg.goal_radius_m)
        truncated = (not success) and steps >= cfg.max_episode_steps
        return Outcome(reward, success, bool(truncated))

    @staticmethod
    def measure(obs) -> float:
        return float(np.linalg.norm(np.asarray(obs, dtype=float)[2:4]))

    def step_reward_bound(self) -> float:
        """(1 + alpha_dis) times the workspace's x and y spans: |d_x| + |d_y| + alpha d_ee."""
        cfg = self.config
        span = np.asarray(cfg.workspace_high_m, float) - np.asarray(cfg.workspace_low_m, float)
        return float((1.0 + cfg.alpha_dis) * (span[0] + span[1]))

    def success_threshold(self) -> Tuple[str, float]:
        return 'success radius', float(self.config.goal_radius_m)

    def stop_outcome(self, obs, steps: int) -> Outcome:
        """
        Return Object-Moving's stop: holding still from the stop to T, less a step's range.

        At step t, where the arm stopped (``obs``, step reward r_t), the reward is
        (T - t + 1) r_t - (hi - lo). Holding still from there (action 0: the tool and the
        object stay, each step earns r_t) completes the execution with a return (hi - lo)
        higher, and the best completion from that state is no lower than holding still:
        a stop is worse than continuing, for every method (the life reward is paid on
        success only), so a policy that maximises its return never seeks one. It is not
        below every completed execution, as the base rule is: that least bound is
        T lo - (t - 1) hi - (hi - lo) = -44.6 at the first step and 2.0 lower at each
        step after ([lo, hi] = [-2.03, 2.03] a step over the workspace), six or more idle
        episodes' worth (an episode that never touches the object returns about -7), and
        SAC under it learnt to keep away from the object (0 successes in 2,500 episodes
        for both methods; a constant -12 rose to 15 of 250 and fell back to 0; the sim
        README, "The safety envelope").
        """
        lo, hi = self.step_reward_range()
        T = self.config.max_episode_steps
        reward = self.outcome(obs, steps).reward
        return Outcome(float((T - steps + 1) * reward - (hi - lo)), False, False)

    def state(self, obs) -> Tuple[float, float, float]:
        """Return the object's centre: (x, y) on the table, half its height above it; m."""
        x, y = self.object_xy(obs)
        return float(x), float(y), float(self.config.object_height_m) / 2.0

    def object_xy(self, obs) -> np.ndarray:
        """Return the object's (x, y) from an observation."""
        return np.asarray(obs[2:4], dtype=float) + np.asarray(self.config.goal_xy_m, float)

    def start_problem(self, obs, tolerance_m: float = 0.02) -> str:
        """Return why the object is not in the start region (grown by ``tolerance_m``)."""
        cfg = self.config
        xy = self.object_xy(obs)
        low = np.asarray(cfg.object_start_low_m, float) - tolerance_m
        high = np.asarray(cfg.object_start_high_m, float) + tolerance_m
        if np.all(xy >= low) and np.all(xy <= high):
            return ''
        return ('put the object back: it is at (%.3f, %.3f) m, the start region is '
                'x %.2f..%.2f, y %.2f..%.2f m'
                % (xy[0], xy[1], low[0], high[0], low[1], high[1]))


class DoorOpeningTask(Task):
    """
    Door-Opening: obs = (tool rotation about x, tool y, tool z, handle, door angle).

    Reward theta_door / theta_target (paper eq. OD_TASK_reward) plus ``handle_reward``
    times the handle's progress (its angle over ``unlatch_rad``, at most 1, and 1 once the
    door is open: outside the paper, see :mod:`lifespan_sim.door_opening`); times
    (1 + T - t) on the success step with ``success_bonus``, plus ``success_extra`` there;
    success at the target angle; truncated at T.
    """

    name = 'door_opening'
    action_size, observation_size = 3, 5
    measure_name = 'door_angle_rad'
    gamma_b = 0.9
    sac_options = {'ent_coef': 0.05, 'gradient_steps': 4}

    def outcome(self, obs, steps: int) -> Outcome:
        cfg = self.config
        door = float(obs[4])
        success = door >= cfg.target_angle_rad
        truncated = (not success) and steps >= cfg.max_episode_steps
        reward = door / cfg.target_angle_rad + cfg.handle_reward * self.handle_progress(obs)
        if success and cfg.success_bonus:
            reward *= 1 + cfg.max_episode_steps - steps
        if success:
            reward += cfg.success_extra
        return Outcome(float(reward), bool(success), bool(truncated))

    @staticmethod
    def measure(obs) -> float:
        return float(obs[4])

    def step_reward_bound(self) -> float:
        """1: a step that does not end the episode has the door short of the target."""
        return 1.0

    def step_reward_range(self) -> Tuple[float, float]:
        """
        Return (-DOOR_BELOW_RAD / target, 1 + handle_reward).

        The door is short of the target, never shut beyond it, and the handle's progress is
        at most 1. The door's end stop is at -0.01 rad; :data:`DOOR_BELOW_RAD` is twice
        that, for the solver's penetration of the stop.
        """
        cfg = self.config
        return -DOOR_BELOW_RAD / float(cfg.target_angle_rad), 1.0 + float(cfg.handle_reward)

    def handle_progress(self, obs) -> float:
        """Return the handle's angle over ``unlatch_rad`` in [0, 1]; 1 with the door open."""
        handle, door = float(obs[3]), float(obs[4])
        if door >= DOOR_OPEN_RAD:
            return 1.0
        return min(max(handle / float(self.config.unlatch_rad), 0.0), 1.0)

    def success_threshold(self) -> Tuple[str, float]:
        return 'target angle', float(self.config.target_angle_rad)

    def state(self, obs) -> Tuple[float, float]:
        """Return the door's hinge and handle angles, rad (the joint names' order)."""
        return float(obs[4]), float(obs[3])

    def start_problem(self, obs, tolerance_rad: float = np.radians(2.0)) -> str:
        """Return why the door or the handle is not shut (within ``tolerance_rad``)."""
        handle, door = float(obs[3]), float(obs[4])
        if abs(door) <= tolerance_rad and abs(handle) <= tolerance_rad:
            return ''
        return ('the door (%.1f deg) or the handle (%.1f deg) is not back within %.1f deg; '
                'shut it' % (np.degrees(door), np.degrees(handle), np.degrees(tolerance_rad)))


#: What a task publishes of its scene each step: a PoseStamped of (x, y, z), or a JointState.
STATE_KINDS = ('pose', 'joints')


@dataclass(frozen=True)
class TaskState:
    """
    The task's state topic of sim_node and hardware_node, built from ``Task.state(obs)``.

    :param topic: the topic under the node, e.g. ``~/object_pose``.
    :param kind: ``pose`` (a PoseStamped at the values x, y, z) or ``joints`` (a
        JointState of ``names`` at the values).
    :param names: the joint names of a ``joints`` state, one per value.
    """

    topic: str
    kind: str
    names: Tuple[str, ...] = ()


@dataclass(frozen=True)
class TaskSpec:
    """
    A task, all in one place: every table of the graph is read from its spec.

    :param name: the task's name (the ``task`` parameter of every node).
    :param rules: its :class:`Task` subclass (``rules.name == name``).
    :param config: its config dataclass (a :class:`lifespan_sim.base.TaskConfig`), or
        ``'module:Name'``, imported on first use.
    :param env: its pybullet env class (a :class:`lifespan_sim.base.ToolTaskEnv`), called
        as ``env(config, render_mode=None, gui=False)``, or ``'module:Name'``.
    :param state: its state topic.
    :param measure_label: the report's label of the task measure, with its unit.
    :param gym_id: its gymnasium id ('' = none); the keyword arguments of ``gym.make``
        are config fields.
    :param camera: (eye, target) of the contact-frame figure (None: the env's own).
    :param hardware: its robot side (:mod:`lifespan_sim.hardware.tasks`), or
        ``'module:Name'``; None: simulation only.
    :param paper: the paper's ours/baseline factor on mean RUL by tool (``'*'``: every
        tool), for the grid's report; empty for a task outside the paper.
    """

    name: str
    rules: type
    config: Union[str, Callable]
    env: Union[str, Callable]
    state: TaskState
    measure_label: str
    gym_id: str = ''
    camera: Optional[Tuple[Tuple[float, float, float], Tuple[float, float, float]]] = None
    hardware: Union[str, Callable, None] = None
    paper: Mapping[str, object] = field(default_factory=dict)

    def config_class(self) -> type:
        """Return the config dataclass (imported on first use)."""
        return _resolve(self.config)

    def env_class(self) -> Callable:
        """Return the pybullet env class (imported on first use)."""
        return _resolve(self.env)

    def hardware_side(self):
        """Return the robot side, or None for a task that runs in simulation only."""
        return None if self.hardware is None else _resolve(self.hardware)

    def make_env(self, render_mode: Optional[str] = None, **config):
        """Return the env with config fields ``config`` (gymnasium's entry point too)."""
        cls = self.config_class()
        if isinstance(config.get('randomization'), dict):
            rand = type(cls().randomization)
            config['randomization'] = rand(**config['randomization'])
        return self.env_class()(cls(**config), render_mode=render_mode)


def _resolve(ref):
    """Return ``ref``, or the object a ``'module:Name'`` string names."""
    if not isinstance(ref, str):
        return ref
    module, _, name = ref.partition(':')
    return getattr(importlib.import_module(module), name)


#: The task registry: name -> spec. Register a task with :func:`register`.
TASKS: Dict[str, TaskSpec] = {}


def register(spec: TaskSpec) -> TaskSpec:
    """
    Register a task (and its gymnasium id); ValueError if the spec is not consistent.

    The config, env and hardware side are not imported here: a registered task costs
    nothing until it is used.
    """
    problems = []
    if not (isinstance(spec.rules, type) and issubclass(spec.rules, Task)):
        problems.append('rules must be a Task subclass, got %r' % (spec.rules,))
    elif spec.rules.name != spec.name:
        problems.append('rules.name is %r, the spec %r' % (spec.rules.name, spec.name))
    if spec.name in TASKS:
        problems.append('a task named %r is registered already' % spec.name)
    if spec.state.kind not in STATE_KINDS:
        problems.append('state.kind must be one of %s, got %r'
                        % (STATE_KINDS, spec.state.kind))
    if not spec.state.topic or not spec.measure_label:
        problems.append('the state topic and the measure label must not be empty')
    if problems:
        raise ValueError('cannot register task %r: %s' % (spec.name, '; '.join(problems)))
    TASKS[spec.name] = spec
    if spec.gym_id:
        import gymnasium as gym
        if spec.gym_id not in gym.registry:
            gym.register(id=spec.gym_id, entry_point=spec.make_env, max_episode_steps=None)
    return spec


def unregister(name: str) -> None:
    """Remove a registered task and its gymnasium id (a test's own task, after it)."""
    spec = TASKS.pop(name)
    if spec.gym_id:
        import gymnasium as gym
        gym.registry.pop(spec.gym_id, None)


def task_names() -> Tuple[str, ...]:
    """Return the registered tasks' names."""
    return tuple(TASKS)


def task_entry(name: str) -> TaskSpec:
    """Return the registered task ``name``; ValueError naming the known ones."""
    if name not in TASKS:
        raise ValueError('task must be one of %s, got %r' % (task_names(), name))
    return TASKS[name]


def task_rules(name: str) -> type:
    """Return the :class:`Task` subclass of the registered task ``name``."""
    return task_entry(name).rules


def make_task(name: str, **config) -> Tuple[Task, object]:
    """Return ``(task, config)`` for task ``name`` with config fields ``config``."""
    entry = task_entry(name)
    cfg = entry.config_class()(**config)
    return entry.rules(cfg), cfg


def make_task_env(name: str, render_mode=None, **config):
    """Return the pybullet env of task ``name`` with config fields ``config``."""
    return task_entry(name).make_env(render_mode, **config)


register(TaskSpec(
    'object_moving', ObjectMovingTask, 'lifespan_sim.object_moving:ObjectMovingConfig',
    'lifespan_sim.object_moving:ObjectMovingEnv', TaskState('~/object_pose', 'pose'),
    'final object-goal distance (m)', gym_id='lifespan/ObjectMoving-v0',
    camera=((0.34, 0.52, 0.40), (0.44, 0.0, 0.04)),
    hardware='lifespan_sim.hardware.tasks:TableTask',
    paper={'*': '1.33-8.01x across Tools 1-4'}))
register(TaskSpec(
    'door_opening', DoorOpeningTask, 'lifespan_sim.door_opening:DoorOpeningConfig',
    'lifespan_sim.door_opening:DoorOpeningEnv',
    TaskState('~/door_state', 'joints', ('door_hinge', 'door_handle')),
    'final door angle (rad)', gym_id='lifespan/DoorOpening-v0',
    hardware='lifespan_sim.hardware.tasks:DoorTask',
    paper={'tool1': 4.61, 'tool2': 6.49}))
