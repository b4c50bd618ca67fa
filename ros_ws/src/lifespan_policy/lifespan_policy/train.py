"""
In-process training of the paper's methods (the fast path).

SAC from stable-baselines3 with the lifespan replay buffer, the task env and the FEA in
one process.

Methods (paper, "Baselines for Comparison"):

- ``ours``: R_task + gamma_b^(T-t) R_life, R_life from ARN over the episodes' RULs;
- ``baseline``: the task reward only;
- ``static``: R_life = -1/eta + 1 (no ARN), with the same credit assignment;
- ``torque``: ARN over the episode's flange torque (mean over the steps of |tau|),
  R = 1 - normalised torque.

The RUL is the FEA's default pipeline (load conditioning, signed stress): never the raw
substep one.
"""

from dataclasses import dataclass, field
import math
from typing import Callable, Dict, List, Optional

from lifespan_fea.damage import RUL_CAP
from lifespan_policy.arn import ArnConfig
from lifespan_policy.buffer import LifespanReplayBuffer
from lifespan_policy.wrappers import ElapsedTime, LifespanInfo
from lifespan_sim.tasks import task_names, task_rules
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

METHODS = ('ours', 'baseline', 'static', 'torque', 'ours_damage')
#: The task measure of an observation (name, function): the object-goal distance (m) for
#: Object-Moving, the door angle (rad) for Door-Opening; from each task's rules.


def task_measure_function(task: str):
    """Return the task measure of a registered task: a function of an observation."""
    return task_rules(task).measure


def task_measure(task: str, obs) -> float:
    """Return the task measure of an observation (see :func:`task_measure_function`)."""
    return task_measure_function(task)(np.asarray(obs, dtype=float))


#: ``lifespan-train --time-limit`` and learner_node's ``time_limit``: how the critic treats
#: the time limit, as :attr:`TrainConfig.bootstrap_time_limit` (``task``: the task's rule).
TIME_LIMITS = {'task': None, 'bootstrap': True, 'terminal': False}


@dataclass(frozen=True)
class TrainConfig:
    """
    One training run (paper's table: B = 32, gamma = 0.99, gamma_b 0.95 / Door 0.9).

    :param method: one of :data:`METHODS`.
    :param task: a registered task (lifespan_sim.tasks: object_moving, door_opening).
    :param tool: built-in tool id.
    :param seed: seeds SAC, the env's resets and torch.
    :param gamma_b: credit-assignment decay; None = the paper's for the task.
    :param arn_mode: ``'linear'`` (the paper) or ``'log'``.
    :param rul_cap: the RUL reported for an episode that does no damage at all.
    :param env_overrides: fields of the task's config to change (e.g. ``goal_radius_m``;
        on the graph path these are the robot node's parameters).
    :param bootstrap_time_limit: whether the critic bootstraps at the time limit (SB3's
        ``handle_timeout_termination``); None: the task's default, False for both tasks,
        whose T ends the episode (see :attr:`time_limit_bootstrap`).
    :param learning_rate: Adam's step of the actor, the critics and the entropy
        coefficient (the paper gives none; SB3's default 3e-4).
    :param tau: the target critics' Polyak factor (the paper gives none; SB3's 0.005).
    :param target_entropy: the entropy the automatic coefficient holds the policy to; None:
        SB3's ``'auto'``, -dim(action) (-2 on Object-Moving). The paper gives none. Moot on
        the door, whose coefficient is fixed (its ``sac_options``).
    :param observe_time: append t / T to the observation (:class:`~lifespan_policy.wrappers.
        ElapsedTime`; outside the paper, whose observation has no time). In-process runs
        only: the graph's messages and ``policy_node`` carry the task's observation.
    :param fea_model: the FEA model of the in-process RUL, ``'plane_stress'`` (the paper's)
        or ``'plate'`` (with bending; :attr:`lifespan_fea.rul.FeaConfig.model`). On the
        graph path fea_node's ``model`` parameter decides.
    """

    method: str = 'ours'
    task: str = 'object_moving'
    tool: str = 'tool1'
    seed: int = 0
    batch_size: int = 32
    gamma: float = 0.99
    gamma_b: Optional[float] = None
    learning_starts: int = 200
    buffer_size: int = 100_000
    learning_rate: float = 3e-4
    tau: float = 0.005
    target_entropy: Optional[float] = None
    arn_mode: str = 'linear'
    rul_cap: float = RUL_CAP
    sac_kwargs: Dict = field(default_factory=dict)
    env_overrides: Dict = field(default_factory=dict)
    bootstrap_time_limit: Optional[bool] = None
    observe_time: bool = False
    fea_model: str = 'plane_stress'

    def __post_init__(self):
        from lifespan_fea.rul import MODELS
        if self.fea_model not in MODELS:
            raise ValueError('fea_model must be one of %s, got %r' % (MODELS, self.fea_model))
        if self.method not in METHODS:
            raise ValueError('method must be one of %s, got %r' % (METHODS, self.method))
        if self.method == 'ours_damage' and self.arn_mode != 'linear':
            raise ValueError("ours_damage's bounds are linear (a log form would saturate "
                             'what a breaking execution costs), got arn_mode %r' % self.arn_mode)
        if self.task not in task_names():
            raise ValueError('task must be one of %s, got %r' % (task_names(), self.task))
        for name in ('batch_size', 'buffer_size'):
            if int(getattr(self, name)) < 1:
                raise ValueError('%s must be >= 1, got %r' % (name, getattr(self, name)))
        if not (math.isfinite(self.learning_rate) and self.learning_rate > 0):
            raise ValueError('learning_rate must be finite and > 0, got %r' % self.learning_rate)
        if not (math.isfinite(self.tau) and 0 < self.tau <= 1):
            raise ValueError('tau must be in (0, 1], got %r' % self.tau)
        if self.target_entropy is not None and not math.isfinite(self.target_entropy):
            raise ValueError('target_entropy must be finite (or None: -dim(action)), got %r'
                             % self.target_entropy)
        if self.learning_starts < 0:
            raise ValueError('learning_starts must be >= 0, got %r' % self.learning_starts)
        import dataclasses
        from lifespan_sim.tasks import task_entry
        from lifespan_tools.tool import load_tool
        cls = task_entry(self.task).config_class()
        unknown = set(self.env_overrides) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError('env_overrides %s are not fields of %s'
                             % (sorted(unknown), cls.__name__))
        if 'tool' in self.env_overrides:
            raise ValueError("env_overrides may not set 'tool': it is TrainConfig.tool")
        # Before any env is built: a bad tool id or file (ToolFileError), and the task's
        # own checks of its config (e.g. a tool the door has no ready pose for).
        # (Nested ranges, given as mappings, are the env factory's to convert.)
        load_tool(self.tool)
        cls(tool=self.tool, **{k: v for k, v in self.env_overrides.items()
                               if not isinstance(v, dict)})

    @property
    def time_limit_bootstrap(self) -> bool:
        """
        Return whether SB3 bootstraps Q at the time limit (``handle_timeout_termination``).

        By default no, for either task: the paper's episode ends at T, the observation has
        no time, and success ends the episode without a bootstrap.

        - Door-Opening: bootstrapping at the time limit values holding the door short of
          the target at r / (1 - gamma), about 100 steps of reward, against at most 6 for
          opening it: SAC learnt to open it (92% of the episodes by 1,500 steps) and then
          un-learnt it, ending at 0.30-0.37 rad (docs/results/policy_sessions, "Why SAC
          did not open the door").
        - Object-Moving (every task reward negative): a failed episode's states end only
          at the time limit, so with a bootstrap nothing anchors their value; the critic
          overestimated them (above 0, growing along the episode) and the policy stopped
          finishing on Tool3 (baseline >= 90% on 2 of 5 seeds bootstrapped, on every seed
          without; README, "The time limit as the episode's end").
        """
        if self.bootstrap_time_limit is not None:
            return bool(self.bootstrap_time_limit)
        return bool(task_rules(self.task).time_limit_bootstrap)

    @property
    def decay(self) -> float:
        """Return gamma_b: as given, else 0.95 (Object-Moving) or 0.9 (Door-Opening)."""
        if self.gamma_b is not None:
            return float(self.gamma_b)
        return float(task_rules(self.task).gamma_b)


def buffer_kwargs(config: TrainConfig) -> Dict:
    """Return the replay_buffer_kwargs of a method."""
    life = {'ours': 'arn', 'torque': 'arn', 'static': 'static', 'baseline': 'none',
            'ours_damage': 'damage'}
    return {'gamma_b': config.decay, 'life_reward': life[config.method],
            'value_key': 'torque' if config.method == 'torque' else 'rul',
            'arn': ArnConfig(mode=config.arn_mode, invert=config.method == 'torque'),
            'handle_timeout_termination': config.time_limit_bootstrap,
            # an episode at the RUL cap loaded nothing (ours_damage's bound leaves it out)
            'untouched_rul': config.rul_cap}


def fea_estimator(model, cap: float = RUL_CAP) -> Callable:
    """Return estimator(history) -> RUL with the FEA's default pipeline, capped at ``cap``."""
    from lifespan_fea.rul import estimate_rul

    def estimate(history) -> float:
        rul = estimate_rul(model, history).rul
        return float(min(rul, cap)) if not math.isnan(rul) else rul
    return estimate


def make_env(config: TrainConfig, estimator: Optional[Callable] = None, log=None):
    """Build the wrapped task env of a run."""
    from lifespan_sim.tasks import make_task_env
    env = make_task_env(config.task, tool=config.tool, **config.env_overrides)
    measure = task_measure_function(config.task)
    if config.observe_time:          # inside LifespanInfo, which the checkpoint's state reads
        env = ElapsedTime(env, env.unwrapped.config.max_episode_steps)
        return LifespanInfo(env, estimator, log, measure=lambda obs: measure(obs[:-1]))
    return LifespanInfo(env, estimator, log, measure=measure)


#: SAC options of a task beyond SB3's defaults (``TrainConfig.sac_kwargs`` overrides them).
#: Door-Opening: a fixed entropy coefficient. With SB3's automatic one (starting at 1.0,
#: target entropy -3) and a 6-step episode of rewards of order 1, SAC reached 53% success
#: and fell back to 0% (Tool1, seed 0); with 0.05 it ended at 100% of 30 deterministic
#: trials on Tool1, seeds 0 and 1 (docs/results/policy_sessions, "Why SAC did not open
#: the door"). And four gradient steps per env step (SB3's default: one): under the robot's
#: safety envelope the door opens only through a full press and a fast pull beside force
#: stops, and with one step SAC on Tool1 seed 0 learnt to keep still (0 successes in
#: 2,000 episodes); with four it opened the door in 125 of 250 episodes by episode 500
#: (docs/results/sim_studies, "The safety envelope").


def make_sac(config: TrainConfig, env):
    """SB3 SAC with the lifespan replay buffer of the run's method."""
    from stable_baselines3 import SAC
    kwargs = {'batch_size': config.batch_size, 'gamma': config.gamma,
              'learning_starts': config.learning_starts, 'buffer_size': config.buffer_size,
              'learning_rate': config.learning_rate, 'tau': config.tau,
              'target_entropy': ('auto' if config.target_entropy is None
                                 else float(config.target_entropy)),
              'seed': config.seed, 'replay_buffer_class': LifespanReplayBuffer,
              'replay_buffer_kwargs': buffer_kwargs(config), 'verbose': 0}
    kwargs.update(task_rules(config.task).sac_options)
    kwargs.update(config.sac_kwargs)
    return SAC('MlpPolicy', env, **kwargs)


class EpisodeRecorder(BaseCallback):
    """
    SB3 callback: one row per finished episode, read from its terminal ``info``.

    A row holds the episode id, the steps so far, success, RUL, torque, the task measure
    (object-goal distance or door angle) and the ARN bounds. The same figures go to SB3's
    logger (tensorboard when the run has one) as means over its log interval, under
    ``lifespan/``: ``log10_rul``, ``success``, ``task_measure``, ``arn_lower``,
    ``arn_upper`` and the count of refused RULs, ``rul_failures``.

    :param rows: rows to continue (a resumed run's log).
    """

    def __init__(self, rows: Optional[List[Dict]] = None):
        super().__init__()
        self.rows: List[Dict] = list(rows or [])

    def _on_step(self) -> bool:
        norm = self.model.replay_buffer.normalizer
        for info, done in zip(self.locals['infos'], self.locals['dones']):
            if done:
                self.rows.append({
                    'episode': int(info.get('episode_id', len(self.rows))),
                    'timesteps': self.num_timesteps,
                    'success': bool(info.get('task_success', False)),
                    'rul': float(info.get('rul', np.nan)),
                    'torque': float(info.get('torque', np.nan)),
                    'task_measure': float(info.get('task_measure', np.nan)),
                    'arn_lower': np.nan if norm.lower is None else float(norm.lower),
                    'arn_upper': np.nan if norm.upper is None else float(norm.upper)})
                self._log(self.rows[-1])
        return True

    def _log(self, row: Dict) -> None:
        log = self.logger.record_mean
        if math.isfinite(row['rul']) and row['rul'] > 0:
            log('lifespan/log10_rul', math.log10(row['rul']))
        log('lifespan/success', float(row['success']))
        for key in ('task_measure', 'arn_lower', 'arn_upper', 'torque'):
            if math.isfinite(row[key]):
                log('lifespan/' + key, row[key])
        self.logger.record('lifespan/rul_failures', self.model.replay_buffer.failed_values)


def tool_model(tool: str, fea_model: str = 'plane_stress'):
    """Return the prepared FEA model of a tool (the default pipeline, the disk cache)."""
    from lifespan_fea.rul import FeaConfig, ToolModel
    from lifespan_fea.service import default_cache_dir
    return ToolModel.from_id(tool, FeaConfig(model=fea_model), cache_dir=default_cache_dir())


def make_run_env(config: TrainConfig, model=None, log=None):
    """
    Return the wrapped env of a run, with the FEA estimator of its tool.

    :param model: the tool's prepared :class:`lifespan_fea.rul.ToolModel` (built with the
        default pipeline, the config's :attr:`~TrainConfig.fea_model` and the cache if None).
    """
    if model is None:
        model = tool_model(config.tool, config.fea_model)
    # Every method records the RUL (for evaluation and the curves); only the buffer of
    # 'ours' and 'static' turns it into a reward.
    return make_env(config, fea_estimator(model, config.rul_cap), log)


def train(config: TrainConfig, total_timesteps: int, model=None, log=None):
    """Train one run in-process (no files); return ``(sac, episode_rows)``."""
    sac = make_sac(config, make_run_env(config, model, log))
    recorder = EpisodeRecorder()
    sac.learn(total_timesteps=total_timesteps, callback=recorder)
    return sac, recorder.rows
