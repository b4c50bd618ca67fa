"""
The replay buffer of lifespan-guided SAC: credit assignment and ARN at sampling time.

Paper, eq. credit_assign and eq. DRFP: a transition at step t of an episode that ended at
step T (its own last step) and was successful trains on

    R = R_task + gamma_b^(T - t) * R_life^(e),   R_life^(e) = 1{success} * norm_e(value),

where norm_e uses the normaliser's bounds *at sampling time* (Algorithm 1 relabels every
transition of an episode once its RUL is known). ``ours_damage`` (outside the paper,
``life_reward='damage'``) trains on R_task + gamma_b^(T - t) R_dmg^(e) for *every* ended
episode, with R_dmg^(e) = 1{success} - p D_e / D_upper, p the success share of the last
500 ended episodes (the cost of damage grows as the task is learnt), D_e = 1 / (RUL_e + 1) the
execution's damage and D_upper ARN's upper bound (the 95th percentile of the damages of
the last 500 episodes that loaded the tool, success or not, EMA-smoothed; an episode whose
RUL reached ``untouched_rul``, the RUL cap, loaded nothing and moves no bound), linear and
unclipped (:meth:`LifespanReplayBuffer.damage_reward`).

An SB3 ``ReplayBuffer`` subclass, passed to SAC as ``replay_buffer_class``
(``HerReplayBuffer`` is the precedent for episode bookkeeping and relabelling at sampling
time):

- every transition stores its step index t and its episode id;
- when an episode ends, its value (the RUL, or the torque for the torque baseline) and
  its task success are read from the terminal ``info`` (put there by
  :class:`lifespan_policy.wrappers.LifespanInfo`) and attached to the episode;
- transitions of an episode still running get no life reward;
- an episode whose value is missing or not finite (e.g. the FEA refused a contact off the
  tool) gets no life reward and is counted (:attr:`failed_values`); it is not dropped;
- the buffer wraps around: a slot's episode link is overwritten with the slot, and the
  episode table has room for every episode that can still have a transition stored;
- every ended episode moves the ARN bounds (:meth:`AdaptiveRewardNormalizer.end_episode`:
  a successful one with its value, a failed one without);
- a step the env flagged as bad data (``info['bad_data']``, non-finite observation,
  reward or wrench: :class:`~lifespan_policy.wrappers.LifespanInfo`) is not stored: the
  episode ends there as failed, with no life reward (before, SB3 stored it as a
  zero-reward self-loop and bootstrapped from it);
- :meth:`cut_running_episodes` closes episodes that will not be continued (a run resumed
  from a checkpoint saved mid-episode starts a fresh episode): their transitions get no
  life reward and the next transition opens a new episode at t = 0 (before, it was filed
  under the cut episode's id and got another episode's R_life).
"""

from collections import deque
import math
from typing import Any, Dict, List, Optional

from lifespan_policy.arn import AdaptiveRewardNormalizer, ArnConfig
import numpy as np
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples

#: life-reward kinds: 'arn' (ours, torque), 'static' (R = -1/eta + 1), 'none' (baseline),
#: 'damage' (ours_damage: every episode, from its damage; :func:`damage_of`)
LIFE_REWARDS = ('arn', 'static', 'none', 'damage')


def damage_of(rul: np.ndarray) -> np.ndarray:
    """Return an execution's damage D = 1 / (RUL + 1) (its worst element's) from its RUL."""
    return 1.0 / (np.asarray(rul, dtype=float) + 1.0)


class LifespanReplayBuffer(ReplayBuffer):
    """
    SB3 replay buffer with the lifespan-guided reward (see the module docstring).

    :param gamma_b: decay of the credit assignment (paper: 0.95, Door-Opening 0.9).
    :param life_reward: ``'arn'``, ``'static'`` or ``'none'``.
    :param value_key: the terminal ``info`` key of the episode's value (``'rul'``, or
        ``'torque'`` for the torque baseline).
    :param arn: the normaliser's config (``'arn'`` only).
    """

    def __init__(self, buffer_size: int, observation_space, action_space, device='auto',
                 n_envs: int = 1, optimize_memory_usage: bool = False,
                 handle_timeout_termination: bool = True, gamma_b: float = 0.95,
                 life_reward: str = 'arn', value_key: str = 'rul',
                 arn: Optional[ArnConfig] = None, untouched_rul: Optional[float] = None):
        super().__init__(buffer_size, observation_space, action_space, device=device,
                         n_envs=n_envs, optimize_memory_usage=optimize_memory_usage,
                         handle_timeout_termination=handle_timeout_termination)
        if not 0.0 <= gamma_b <= 1.0:
            raise ValueError('gamma_b must lie in [0, 1]')
        if n_envs != 1:
            raise ValueError('the lifespan buffer takes one env (n_envs=1): the life reward '
                             "is added to SB3's sample, whose env index SB3 draws inside it")
        if life_reward not in LIFE_REWARDS:
            raise ValueError('life_reward must be one of %s' % (LIFE_REWARDS,))
        self.gamma_b = float(gamma_b)
        self.life_reward = life_reward
        self.value_key = value_key
        #: ours_damage: an episode of this RUL or more loaded nothing (None: every one did)
        self.untouched_rul = untouched_rul
        #: ours_damage: the last ended episodes' successes (p, the weight of the damage cost)
        self.recent_success: deque = deque(maxlen=(arn or ArnConfig()).capacity)
        self.normalizer = AdaptiveRewardNormalizer(arn or ArnConfig())
        shape = (self.buffer_size, self.n_envs)
        self.steps = np.zeros(shape, dtype=np.int64)
        self.episodes = np.full(shape, -1, dtype=np.int64)
        # Episode table, indexed by id % capacity; the owner column tells whose slot it is.
        cap = self.buffer_size * self.n_envs + self.n_envs + 1
        self._ep_owner = np.full(cap, -1, dtype=np.int64)
        self._ep_last = np.full(cap, -1, dtype=np.int64)       # T, -1 while running
        self._ep_value = np.full(cap, np.nan)
        self._ep_success = np.zeros(cap, dtype=bool)
        self._t = np.zeros(self.n_envs, dtype=np.int64)
        self._current = np.arange(self.n_envs, dtype=np.int64)
        self._next_id = self.n_envs
        for e in range(self.n_envs):
            self._open(int(self._current[e]))
        self.episodes_ended = 0
        self.failed_values = 0
        #: episodes closed without their end (resumed runs); bad-data steps dropped
        self.cut_episodes = 0
        self.bad_steps = 0

    def __setstate__(self, state: Dict[str, Any]) -> None:
        """Restore a pickled buffer (a checkpoint's); fields it predates get their defaults."""
        self.__dict__.update(state)
        self.__dict__.setdefault('untouched_rul', None)
        if 'recent_success' not in self.__dict__:
            self.recent_success = deque(maxlen=self.normalizer.config.capacity)

    def _open(self, episode: int) -> None:
        k = episode % len(self._ep_owner)
        self._ep_owner[k], self._ep_last[k] = episode, -1
        self._ep_value[k], self._ep_success[k] = np.nan, False

    def add(self, obs, next_obs, action, reward, done, infos: List[Dict[str, Any]]) -> None:
        """Store one transition per env; an ending episode gets its value and success."""
        bad = [i for i, info in enumerate(infos) if isinstance(info, dict)
               and info.get('bad_data')]
        if bad:
            if self.n_envs != 1:
                raise ValueError('bad-data steps are only dropped with one env')
            self.bad_steps += 1
            self._end(0, {}, how='bad')          # nothing stored; the episode failed here
            return
        self.steps[self.pos] = self._t
        self.episodes[self.pos] = self._current
        super().add(obs, next_obs, action, reward, done, infos)
        self._t += 1
        for e in np.nonzero(np.asarray(done).reshape(-1))[0]:
            self._end(int(e), infos[e] if e < len(infos) else {})

    def cut_running_episodes(self) -> int:
        """Close every episode with stored steps that will not go on; return how many."""
        cut = 0
        for e in range(self.n_envs):
            if self._t[e] > 0:
                self._end(e, {}, how='cut')
                cut += 1
        return cut

    def _end(self, env: int, info: Dict[str, Any], how: str = 'ended') -> None:
        """
        Close the env's episode.

        ``how`` is 'ended' (its terminal step), 'bad' (a bad-data step ended it: failed)
        or 'cut' (it will not go on: no episode end for ARN).
        """
        episode = int(self._current[env])
        k = episode % len(self._ep_owner)
        value = info.get(self.value_key)
        success = how == 'ended' and bool(info.get('task_success', False))
        self._ep_last[k] = self._t[env] - 1
        self._ep_success[k] = success
        finite = value is not None and math.isfinite(float(value))
        if how == 'cut':
            self.cut_episodes += 1
        elif how == 'ended' and not finite:
            self.failed_values += 1
        elif finite:
            self._ep_value[k] = float(value)
        if self.life_reward == 'arn' and how != 'cut':
            self.normalizer.end_episode(float(value) if success and finite else None)
        elif self.life_reward == 'damage' and how != 'cut':
            # The bound is the damage of executions that load the tool, success or not: the
            # ones that touch nothing (D = 1e-12 at the RUL cap) would set it at 1e-12, and
            # the successful ones alone set it 10-1000x below the early contacts (README).
            touched = finite and (self.untouched_rul is None or value < self.untouched_rul)
            self.normalizer.end_episode(float(damage_of(value)) if touched else None)
            self.recent_success.append(bool(success))
        self.episodes_ended += 1
        self._current[env] = self._next_id
        self._next_id += 1
        self._open(int(self._current[env]))
        self._t[env] = 0

    def episode_outcome(self, batch_inds: np.ndarray, env_indices: np.ndarray):
        """
        Return what is known of the episodes of the given transitions.

        ``(closed, success, last, value)``, one entry per transition: whether its episode
        has ended (and is still in the episode table), whether it succeeded, its last step
        T (-1 while running) and its value (the RUL, or the torque; NaN while running or
        when none was estimated).
        """
        episode = self.episodes[batch_inds, env_indices]
        k = episode % len(self._ep_owner)
        closed = (episode >= 0) & (self._ep_owner[k] == episode) & (self._ep_last[k] >= 0)
        return (closed, closed & self._ep_success[k], np.where(closed, self._ep_last[k], -1),
                np.where(closed, self._ep_value[k], np.nan))

    def life_rewards(self, batch_inds: np.ndarray, env_indices: np.ndarray) -> np.ndarray:
        """Return gamma_b^(T - t) R_life for the given transitions (0 where none)."""
        if self.life_reward == 'none':
            return np.zeros(len(batch_inds))
        closed, success, last, value = self.episode_outcome(batch_inds, env_indices)
        # ours_damage: every ended episode; the others: successful ones (the paper's 1{success})
        ok = (closed if self.life_reward == 'damage' else success) & np.isfinite(value)
        out = np.zeros(len(batch_inds))
        if not ok.any():
            return out
        if self.life_reward == 'damage':
            r = self.damage_reward(damage_of(value[ok]), success[ok])
        elif self.life_reward == 'arn':
            r = self.normalizer.normalize(value[ok])
        else:                                   # static: R = -1 / eta + 1
            r = 1.0 - 1.0 / value[ok]
        t = self.steps[batch_inds, env_indices][ok]
        out[ok] = self.gamma_b ** (last[ok] - t) * r
        return out

    def damage_reward(self, damage: np.ndarray, success: np.ndarray) -> np.ndarray:
        """
        Return ours_damage's R_dmg = 1{success} - p D / D_upper (0 before the bound).

        D_upper, ARN's upper bound of the damages of the executions that loaded the tool,
        is the damage worth one success once the task is learnt; p, the success share of
        the last ended episodes, weighs the cost: 0 while nothing succeeds (then R_dmg is
        the success alone, and exploring the contacts costs nothing), towards 1 as the
        task is learnt. An execution that touches nothing earns 0; every other pays for its
        damage, success or not. Linear and unclipped in D: a breaking execution costs in
        proportion to its damage (lifespan_policy README, "ours_damage", with the forms
        before this one and why they taught SAC to touch nothing).
        """
        hi = self.normalizer.upper
        if hi is None or not hi > 0:
            return np.zeros(np.shape(damage))
        recent = self.recent_success
        p = float(np.mean(recent)) if len(recent) else 0.0
        return np.asarray(success, dtype=float) - p * np.asarray(damage, dtype=float) / hi

    def _get_samples(self, batch_inds: np.ndarray, env=None) -> ReplayBufferSamples:
        """
        Return SB3's sample with the life reward added to its rewards.

        SB3 draws the batch and builds the sample (observations, actions, dones with its
        time-limit handling); only the rewards are replaced, by task + life reward, summed
        in float64 and normalised like SB3's own (one env: the env index is 0).
        """
        samples = super()._get_samples(batch_inds, env)
        zeros = np.zeros(len(batch_inds), dtype=np.int64)
        reward = self.rewards[batch_inds, 0] + self.life_rewards(batch_inds, zeros)
        return samples._replace(rewards=self.to_torch(
            self._normalize_reward(reward.reshape(-1, 1).astype(np.float32), env)))
