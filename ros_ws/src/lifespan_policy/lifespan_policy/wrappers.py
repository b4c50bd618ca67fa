"""
The gymnasium wrapper that puts an episode's tool life into its terminal ``info``.

(And :class:`ElapsedTime`, an option outside the paper: the episode's elapsed share in
the observation.)

In SB3 the terminal transition is stored (``replay_buffer.add``) after the env's ``step``
returns, so the end of ``step`` is one clean place for the FEA call: the wrapper collects
the episode's loads, asks its estimator for the RUL when the episode ends, and puts it in
``info['rul']`` for :class:`~lifespan_policy.buffer.LifespanReplayBuffer`. It also puts
the episode's flange torque (``info['torque']``: the mean over the steps of |tau|, the
norm of the step's median flange torque, N m) for the torque baseline.

Every episode starts from a seed of its own, drawn from the wrapper's generator (seeded by
the first ``reset(seed=...)``), and the inner env is always reset with it. The in-process
env and the graph adapter (:mod:`lifespan_policy.graph_env`, which sends the seed in the
``reset`` request) therefore draw the same starts and parameters from the same run seed.

Bad data never reaches the buffer: a non-finite observation, reward or wrench ends the
episode at once (truncated), the last finite observation is returned with a zero reward,
and ``info['bad_data']`` says what and in which episode;
:class:`~lifespan_policy.buffer.LifespanReplayBuffer` does not store that step (the
episode ends there as failed). An estimator that fails (the
FEA refused the history) gives ``rul = nan`` and ``info['rul_error']``: the buffer counts
the episode and gives it no life reward.
"""

import math
from typing import Callable, Optional

import gymnasium as gym
import numpy as np

#: estimator(history) -> RUL; raises ValueError when the history cannot be evaluated.
Estimator = Callable[[object], float]


class LifespanInfo(gym.Wrapper):
    """
    Adds ``rul``, ``torque`` and the episode id to the terminal ``info`` of a task env.

    :param env: a :class:`lifespan_sim.base.ToolTaskEnv` (``load_history()``, ``info``
        with ``ee_wrench`` and ``task_success``).
    :param estimator: the RUL of one episode's load history, or None (no RUL: baseline).
    :param log: called with a message for every bad-data event (default: nothing).
    :param measure: the task measure of the final observation, put in the terminal
        ``info['task_measure']`` (e.g. the object-goal distance); None: not reported.
    """

    def __init__(self, env: gym.Env, estimator: Optional[Estimator] = None, log=None,
                 measure: Optional[Callable] = None):
        super().__init__(env)
        self.measure = measure
        self.estimator = estimator
        self.log = log or (lambda message: None)
        self.episode = -1
        self.bad_data_events = 0
        self.rul_failures = 0
        self._torques = []
        self._last_obs = None
        self.episode_seeds = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self.episode_seeds = np.random.default_rng(seed)
        episode_seed = int(self.episode_seeds.integers(0, 2 ** 31 - 1))
        obs, info = self.env.reset(seed=episode_seed, options=options)
        self.episode += 1
        info['episode_seed'] = episode_seed
        self._torques = []
        self._last_obs = obs
        info['episode_id'] = self.episode
        return obs, info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        wrench = np.asarray(info.get('ee_wrench', np.zeros(6)), dtype=float)
        bad = [name for name, v in (('observation', obs), ('reward', reward),
                                    ('wrench', wrench)) if not np.all(np.isfinite(v))]
        if bad:
            self.bad_data_events += 1
            message = 'episode %d: non-finite %s; the episode ends here, nothing stored' % (
                self.episode, ', '.join(bad))
            self.log(message)
            return self._last_obs, 0.0, False, True, {'bad_data': message,
                                                      'episode_id': self.episode,
                                                      'task_success': False}
        self._last_obs = obs
        self._torques.append(float(np.linalg.norm(wrench[3:6])))
        info['episode_id'] = self.episode
        if terminated or truncated:
            info['torque'] = float(np.mean(self._torques))
            if self.measure is not None:
                info['task_measure'] = float(self.measure(obs))
            info['rul'] = self._rul(info)
        return obs, reward, terminated, truncated, info

    def _rul(self, info) -> float:
        if self.estimator is None:
            return math.nan
        try:
            rul = float(self.estimator(self.env.unwrapped.load_history()))
        except ValueError as exc:               # HistoryError, FeaError: counted
            self.rul_failures += 1
            info['rul_error'] = str(exc)
            self.log('episode %d: no RUL: %s' % (self.episode, exc))
            return math.nan
        if not math.isfinite(rul):
            self.rul_failures += 1
            info['rul_error'] = 'the estimate is not finite (%r)' % rul
            return math.nan
        return rul


class ElapsedTime(gym.Wrapper):
    """
    Appends t / T, the share of the episode's steps taken, to the observation.

    An option outside the paper (whose observation has no time), for runs whose time limit
    ends the episode for the critic: without the time, a state met at the last step (worth
    one reward) and the same state met at the first (worth up to T) are one state to the
    critic. 0 after ``reset``, 1 at the time limit. In-process runs only: the graph's
    messages carry the task's observation.

    :param env: the task env, to be wrapped in turn by :class:`LifespanInfo`.
    :param max_steps: T, the task's ``max_episode_steps``.
    """

    def __init__(self, env: gym.Env, max_steps: int):
        super().__init__(env)
        if int(max_steps) < 1:
            raise ValueError('max_steps must be >= 1, got %r' % max_steps)
        self.max_steps = int(max_steps)
        box = env.observation_space
        self.observation_space = gym.spaces.Box(
            np.append(box.low, 0.0).astype(box.dtype), np.append(box.high, 1.0).astype(box.dtype),
            dtype=box.dtype)
        self._steps = 0

    def _observe(self, obs):
        share = min(self._steps, self.max_steps) / self.max_steps
        return np.append(obs, share).astype(self.observation_space.dtype)

    def reset(self, *, seed=None, options=None):
        obs, info = self.env.reset(seed=seed, options=options)
        self._steps = 0
        return self._observe(obs), info

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._steps += 1
        return self._observe(obs), reward, terminated, truncated, info
