"""
The ``reset`` / ``step`` logic of sim_node, without ROS.

Wraps a task environment and turns every misuse into ``success=False`` and a reason: a
wrong action length, NaN/Inf, a step before the first reset or after the episode ended,
an environment error (including ``pybullet.error``; the episode then ends and the next
``reset`` starts afresh). The node only converts messages.
"""

from dataclasses import dataclass, field
import math
import threading
from typing import List

from lifespan_tools.history import LoadHistory
import numpy as np
import pybullet

#: What an environment may raise on a bad request or a failed simulation.
ENV_ERRORS = (ValueError, RuntimeError, FloatingPointError, pybullet.error)


@dataclass
class StepReply:
    """Plain-value reply of ``step`` (floats finite, lists of floats)."""

    success: bool
    message: str = ''
    observation: List[float] = field(default_factory=list)
    task_reward: float = 0.0
    terminated: bool = False
    truncated: bool = False
    task_success: bool = False
    loads: LoadHistory = field(default_factory=LoadHistory.empty)
    wrench: List[float] = field(default_factory=lambda: [0.0] * 6)
    robot_fault: bool = False
    peak_force_n: float = 0.0
    envelope_stop: str = ''


class SimService:
    """
    Lockstep reset/step over a gymnasium task environment.

    :param env: the environment (owned by the caller, who closes it), or None until
        :meth:`use` gives one (reset and step then answer ``success=False``).
    :param seed: the node's seed; ``reset`` with a negative seed continues its stream.
    """

    def __init__(self, env, seed: int = 0):
        self.env = env
        self._rng = np.random.default_rng(seed)
        self._ready = False
        self._why_none = 'no environment'
        #: The tool is broken (a damage ledger said so): every episode from the next reset
        #: on runs with it broken (:meth:`UR5eWithTool.set_tool_broken`); False mends it.
        self.tool_broken = False
        #: Held by every request and by :meth:`use`: a swap never meets a step halfway.
        self.lock = threading.RLock()

    def use(self, env, why_none: str = ''):
        """Switch to another environment (or None, saying why); an episode ends."""
        with self.lock:
            old, self.env = self.env, env
            self._why_none = why_none or 'no environment'
            self._ready = False
        return old

    @property
    def action_size(self) -> int:
        """Length of a valid action."""
        return int(np.prod(self.env.action_space.shape))

    def reset(self, seed: int):
        """Start an episode: ``(success, message, observation)``."""
        with self.lock:
            return self._reset(seed)

    def _reset(self, seed: int):
        if self.env is None:
            return False, self._why_none, []
        try:
            if seed < 0:
                seed = int(self._rng.integers(0, 2 ** 31 - 1))
            self._apply_tool_state()
            obs, _ = self.env.reset(seed=int(seed))
            observation = _finite(obs, 'observation')
        except ENV_ERRORS as exc:
            self._ready = False
            return False, 'reset failed: %s: %s' % (type(exc).__name__, exc), []
        self._ready = True
        return True, '', observation

    def _apply_tool_state(self) -> None:
        """Break or mend the env's tool when :attr:`tool_broken` differs from it."""
        # Only on a change: each collision-filter call re-sorts Bullet's pairs, and at
        # every reset it would part episodes of equal seeds (see BaseEnv.floor_guard).
        broken = bool(self.tool_broken)
        if getattr(self.env, 'tool_broken', False) != broken:
            self.env.robot.set_tool_broken(broken)
            self.env.tool_broken = broken

    def step(self, action) -> StepReply:
        """Apply one action; misuse gives ``success=False`` and a reason."""
        with self.lock:
            return self._step(action)

    def _step(self, action) -> StepReply:
        a = list(action)
        problem = step_problem(self._ready, a, self.action_size)
        if problem:
            return StepReply(False, problem)
        try:
            obs, reward, terminated, truncated, info = self.env.step(np.asarray(a, float))
            observation = _finite(obs, 'observation')
            reward = _finite([reward], 'task reward')[0]
            loads = info.get('loads') or LoadHistory.empty()
            wrench = _finite(info.get('ee_wrench', np.zeros(6)), 'flange wrench')
        except ENV_ERRORS as exc:
            # The simulation is in an unknown state: the episode ends here.
            self._ready = False
            return StepReply(False, 'step failed, the episode ended (call reset): %s: %s'
                             % (type(exc).__name__, exc))
        if terminated or truncated:
            self._ready = False
        peak = float(getattr(self.env.unwrapped, 'last_peak_force_n', 0.0))
        stop = str(info.get('envelope_stop', ''))
        # A step the safety envelope stopped fails as hardware_node's does (robot_fault
        # for a force stop), and still carries the step's loads and observation: in the
        # simulator it is a failed execution with its damage, not a lost one.
        return StepReply(not stop, 'safety envelope: %s; the episode ended' % stop if stop
                         else '', observation, reward, bool(terminated), bool(truncated),
                         bool(info.get('task_success', False)), loads, wrench,
                         robot_fault=bool(info.get('robot_fault', False)),
                         peak_force_n=peak if math.isfinite(peak) else 0.0,
                         envelope_stop=stop)


def step_problem(ready: bool, action: List[float], size: int) -> str:
    """Return why a ``step`` request cannot be served ('' if it can): no episode, bad action."""
    if not ready:
        return 'no episode in progress: call reset first'
    if len(action) != size:
        return 'action must have %d values, got %d' % (size, len(action))
    if not all(math.isfinite(v) for v in action):
        return 'action contains NaN or Inf'
    return ''


def _finite(values, what: str) -> List[float]:
    """Return ``values`` as floats; FloatingPointError if any is NaN or Inf."""
    out = [float(v) for v in np.asarray(values, dtype=float).reshape(-1)]
    if not all(math.isfinite(v) for v in out):
        raise FloatingPointError('the simulation produced a non-finite %s' % what)
    return out
