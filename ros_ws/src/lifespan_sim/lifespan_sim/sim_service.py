"""
The ``reset`` / ``step`` logic of sim_node, without ROS.

Wraps a task environment and turns every misuse into ``success=False`` and a reason: a
wrong action length, NaN/Inf, a step before the first reset or after the episode ended,
an environment error. The node only converts messages.
"""

from dataclasses import dataclass, field
import math
from typing import List

from lifespan_sim.contacts import ContactSample
import numpy as np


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
    loads: List[ContactSample] = field(default_factory=list)
    wrench: List[float] = field(default_factory=lambda: [0.0] * 6)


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

    def use(self, env, why_none: str = '') -> None:
        """Switch to another environment (or None, saying why); an episode ends."""
        self.env = env
        self._why_none = why_none or 'no environment'
        self._ready = False

    @property
    def action_size(self) -> int:
        """Length of a valid action."""
        return int(np.prod(self.env.action_space.shape))

    def reset(self, seed: int):
        """Start an episode: ``(success, message, observation)``."""
        if self.env is None:
            return False, self._why_none, []
        try:
            if seed < 0:
                seed = int(self._rng.integers(0, 2 ** 31 - 1))
            obs, _ = self.env.reset(seed=int(seed))
        except (ValueError, RuntimeError) as exc:
            self._ready = False
            return False, 'reset failed: %s' % exc, []
        self._ready = True
        return True, '', [float(v) for v in obs]

    def step(self, action) -> StepReply:
        """Apply one action; misuse gives ``success=False`` and a reason."""
        if not self._ready:
            return StepReply(False, 'no episode in progress: call reset first')
        a = list(action)
        if len(a) != self.action_size:
            return StepReply(False, 'action must have %d values, got %d'
                             % (self.action_size, len(a)))
        if not all(math.isfinite(v) for v in a):
            return StepReply(False, 'action contains NaN or Inf')
        try:
            obs, reward, terminated, truncated, info = self.env.step(np.asarray(a, float))
        except (ValueError, RuntimeError) as exc:
            return StepReply(False, 'step failed: %s' % exc)
        if terminated or truncated:
            self._ready = False
        loads = [ContactSample(float(s['time']), s['points'], s['forces'])
                 for s in info.get('loads', [])]
        wrench = [float(v) for v in np.nan_to_num(info.get('ee_wrench', np.zeros(6)))]
        return StepReply(True, '', [float(v) for v in obs], float(reward), bool(terminated),
                         bool(truncated), bool(info.get('task_success', False)), loads,
                         wrench)
