"""
The gymnasium adapter over the robot node's ``reset`` / ``step`` services (the graph path).

:class:`GraphTaskEnv` is a task env whose physics lives in another node (``sim_node`` or
``hardware_node``). It knows nothing of ROS: a *transport* carries its calls, so the same
class runs against the real services (:class:`lifespan_policy.client_node.RosTransport`)
and against anything else that answers like them. Wrapped in
:class:`~lifespan_policy.wrappers.LifespanInfo` with the transport's ``estimate_rul`` as the
estimator, it trains the same SAC, buffer and callbacks as the in-process env.

A transport has three methods:

- ``reset(seed: int) -> observation`` (a seed < 0: the node's own stream);
- ``step(action) -> StepResult``;
- ``estimate_rul(history) -> float`` (the fea_node's ``estimate_rul``).

Each raises :class:`TransportError` when the call fails (no reply within its timeout
after its bounded retries, or ``success=false``), and ``ValueError`` for a refused RUL.

A failed step ends the episode (truncated, zero reward, the last observation) with
``info['transport_error']`` (and ``info['robot_fault']`` when the robot node said
so); the episode's history is then incomplete, so its RUL is
refused (:meth:`GraphTaskEnv.load_history` raises ``ValueError``) and the episode is
counted as a failed value, not rewarded. A failed reset raises: training cannot go on.
"""

from dataclasses import dataclass
from typing import Optional

import gymnasium as gym
from lifespan_sim.tasks import task_names, task_rules
from lifespan_tools.history import LoadHistory
import numpy as np


def spaces(task: str):
    """Return (observation size, action size) of a registered task (its rules)."""
    rules = task_rules(task)
    return rules.observation_size, rules.action_size


class TransportError(RuntimeError):
    """
    A service call that did not succeed (timeout after retries, or success=false).

    :param robot_fault: the robot node said the robot failed (a stop, a lost link...).
    :param start_refused: the robot node refused a reset: the scene is not at its start.
    """

    def __init__(self, message: str, robot_fault: bool = False, start_refused: bool = False):
        super().__init__(message)
        self.robot_fault, self.start_refused = bool(robot_fault), bool(start_refused)


@dataclass
class StepResult:
    """One ``step`` reply, as plain values."""

    observation: np.ndarray
    task_reward: float
    terminated: bool
    truncated: bool
    task_success: bool
    loads: LoadHistory
    ee_wrench: np.ndarray
    peak_force_n: float = 0.0
    envelope_stop: str = ''
    robot_fault: bool = False


class GraphTaskEnv(gym.Env):
    """
    A task env whose steps are service calls (see the module docstring).

    :param task: a registered task (lifespan_sim.tasks; it sets the spaces).
    :param transport: carries ``reset`` / ``step`` (and ``estimate_rul``).
    """

    metadata = {'render_modes': []}

    def __init__(self, task: str, transport):
        if task not in task_names():
            raise ValueError('task must be one of %s, got %r' % (task_names(), task))
        n_obs, n_act = spaces(task)
        self.task = task
        self.transport = transport
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(n_obs,),
                                                dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
        self._history = []
        self._lost: Optional[str] = None
        self._last_obs = None

    def _observation(self, values) -> np.ndarray:
        obs = np.asarray(values, dtype=np.float32)
        if obs.shape != self.observation_space.shape:
            raise TransportError('the robot node sent an observation of %d values; task %s '
                                 'has %d (is it running the same task?)' % (
                                     obs.size, self.task, self.observation_space.shape[0]))
        return obs

    def reset(self, *, seed: Optional[int] = None, options=None):
        super().reset(seed=seed)
        obs = self._observation(self.transport.reset(-1 if seed is None else int(seed)))
        self._history, self._lost, self._last_obs = [], None, obs
        return obs, {}

    def step(self, action):
        try:
            r = self.transport.step([float(a) for a in np.asarray(action).reshape(-1)])
            obs = self._observation(r.observation)
        except TransportError as exc:
            self._lost = str(exc)
            return self._last_obs, 0.0, False, True, {
                'task_success': False, 'transport_error': str(exc), 'ee_wrench': np.zeros(6),
                'robot_fault': exc.robot_fault}
        self._history.append(r.loads)
        self._last_obs = obs
        info = {'task_success': bool(r.task_success),
                'ee_wrench': np.asarray(r.ee_wrench, float), 'loads': r.loads,
                'peak_force_n': float(r.peak_force_n)}
        if r.envelope_stop:
            info.update(envelope_stop=r.envelope_stop, robot_fault=r.robot_fault)
        return obs, float(r.task_reward), bool(r.terminated), bool(r.truncated), info

    def load_history(self) -> LoadHistory:
        """Return the episode's loads so far; ValueError if a step of it was lost."""
        if self._lost is not None:
            raise ValueError('a step of this episode was lost (%s): its load history is '
                             'incomplete' % self._lost)
        return LoadHistory.concat(self._history)
