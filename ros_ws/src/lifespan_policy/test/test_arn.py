"""ARN and the lifespan replay buffer against numbers worked by hand."""

import math

import gymnasium as gym
from lifespan_policy.arn import AdaptiveRewardNormalizer, ArnConfig
from lifespan_policy.buffer import LifespanReplayBuffer
import numpy as np
import pytest


def test_percentile_bounds_and_ema_worked_by_hand():
    # beta = 25 on [1, 2, 3, 4, 5]: numpy's linear percentiles are 2 and 4.
    arn = AdaptiveRewardNormalizer(ArnConfig(capacity=5, beta=25.0, alpha_s=0.5))
    for v in (1.0, 2.0, 3.0, 4.0, 5.0):
        arn.update(v)
    # Sequence: after [1]: (1, 1). [1,2]: P25 = 1.25, P75 = 1.75 -> 0.5 each way:
    # (1.125, 1.375). [1,2,3]: (1.5, 2.5) -> (1.3125, 1.9375). [1..4]: (1.75, 3.25) ->
    # (1.53125, 2.59375). [1..5]: (2, 4) -> (1.765625, 3.296875).
    assert arn.lower == pytest.approx(1.765625) and arn.upper == pytest.approx(3.296875)
    r = arn.normalize([1.765625, 3.296875, 5.0])
    assert r == pytest.approx([0.0, 1.0, (5.0 - 1.765625) / (3.296875 - 1.765625)])
    assert r[2] > 1.0                                  # the paper's form is unclipped
    arn.update(100.0)                                  # the buffer holds the last 5 only
    assert list(arn.history) == [2.0, 3.0, 4.0, 5.0, 100.0]


def test_first_update_takes_the_raw_bounds_and_none_means_zero():
    arn = AdaptiveRewardNormalizer()
    assert arn.normalize([1e6]).tolist() == [0.0]      # no bounds yet
    arn.update(1e6)
    assert (arn.lower, arn.upper) == (1e6, 1e6)
    assert arn.normalize([1e6]).tolist() == [0.0]      # coinciding bounds
    with pytest.raises(ValueError):
        arn.update(math.nan)


def test_log_mode_clips_and_invert_serves_the_torque_baseline():
    arn = AdaptiveRewardNormalizer(ArnConfig(mode='log', beta=0.0, alpha_s=1.0))
    for v in (1e3, 1e5):
        arn.update(v)
    assert (arn.lower, arn.upper) == (3.0, 5.0)
    assert arn.normalize([1e4, 1e7, 10.0, -3.0]) == pytest.approx([0.5, 1.0, 0.0, 0.0])
    torque = AdaptiveRewardNormalizer(ArnConfig(invert=True, beta=0.0, alpha_s=1.0))
    for v in (1.0, 3.0):
        torque.update(v)
    assert torque.normalize([1.0, 2.0, 3.0]) == pytest.approx([1.0, 0.5, 0.0])


def test_state_dict_round_trip_and_frozen_evaluation():
    arn = AdaptiveRewardNormalizer()
    for v in (1.0, 5.0, 9.0):
        arn.update(v)
    other = AdaptiveRewardNormalizer()
    other.load_state_dict(arn.state_dict())
    assert other.normalize([4.0]) == arn.normalize([4.0])
    other.training = False
    other.update(1e9)
    assert other.upper == arn.upper
    with pytest.raises(ValueError):
        AdaptiveRewardNormalizer(ArnConfig(mode='log')).load_state_dict(arn.state_dict())


def _buffer(size=16, **kwargs):
    obs = gym.spaces.Box(-1, 1, (2,), np.float32)
    act = gym.spaces.Box(-1, 1, (1,), np.float32)
    kwargs.setdefault('arn', ArnConfig(beta=0.0, alpha_s=1.0))
    return LifespanReplayBuffer(size, obs, act, device='cpu', **kwargs)


def _episode(buf, n, reward=-1.0, **end_info):
    for t in range(n):
        done = t == n - 1
        info = dict(end_info) if done else {}
        buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([reward]),
                np.array([done]), [info])


def _rewards(buf, inds):
    return buf._get_samples(np.asarray(inds)).rewards.numpy().ravel()


def test_relabelled_rewards_credit_weights_and_success_gating():
    buf = _buffer(gamma_b=0.5)
    _episode(buf, 3, rul=10.0, task_success=True)       # bounds (10, 10): R_life 0
    _episode(buf, 2, rul=30.0, task_success=True)       # bounds (10, 30)
    _episode(buf, 2, rul=20.0, task_success=False)      # failed: no life reward, no update
    _episode(buf, 2)                                     # no value, no success
    buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([-1.0]),
            np.array([False]), [{}])                     # still running
    # Bounds from successful episodes only, as the paper: (10, 30) after a full update
    # with alpha_s = 1 and beta = 0.
    assert (buf.normalizer.lower, buf.normalizer.upper) == (10.0, 30.0)
    r = _rewards(buf, range(10))
    # Episode 0 (RUL 10 -> 0): -1 everywhere. Episode 1 (RUL 30 -> 1): T = 1, so the
    # weights are 0.5^(1-0) and 0.5^0.
    assert r[:3] == pytest.approx([-1, -1, -1])
    assert r[3:5] == pytest.approx([-1 + 0.5, -1 + 1.0])
    assert r[5:7] == pytest.approx([-1, -1])                    # not successful
    assert r[7:10] == pytest.approx([-1, -1, -1])               # no value; running
    # What the buffer knows of each transition's episode (the public view of the table).
    closed, success, last, value = buf.episode_outcome(np.arange(10), np.zeros(10, int))
    assert closed.tolist() == [True] * 9 + [False]
    assert success.tolist() == [True] * 5 + [False] * 5
    assert last.tolist() == [2, 2, 2, 1, 1, 1, 1, 1, 1, -1]
    assert value[:7].tolist() == [10, 10, 10, 30, 30, 20, 20] and np.isnan(value[7:]).all()


def test_the_sampled_reward_follows_the_current_bounds():
    buf = _buffer(gamma_b=1.0)
    _episode(buf, 1, rul=10.0, task_success=True)
    _episode(buf, 1, rul=20.0, task_success=True)                # bounds (10, 20)
    before = _rewards(buf, [1])[0]                               # (20-10)/(20-10) = 1
    _episode(buf, 1, rul=40.0, task_success=True)                # bounds (10, 40)
    after = _rewards(buf, [1])[0]                                # (20-10)/30
    assert before == pytest.approx(-1 + 1.0) and after == pytest.approx(-1 + 1 / 3)


def test_wrap_around_keeps_the_right_episode_links():
    buf = _buffer(size=5, gamma_b=1.0)
    _episode(buf, 3, rul=10.0, task_success=True)
    _episode(buf, 3, rul=30.0, task_success=True)   # wraps: slot 0 now belongs to episode 1
    assert buf.full and buf.pos == 1
    assert buf.episodes[:, 0].tolist() == [1, 0, 0, 1, 1]
    # Episode 0 keeps slots 1-2 with its own link; slot 0 is episode 1's last step.
    r = _rewards(buf, [0, 1, 2, 3, 4])
    assert r == pytest.approx([-1 + 1, -1 + 0, -1 + 0, -1 + 1, -1 + 1])
    for _ in range(10):                             # many more episodes: old links die
        _episode(buf, 1, rul=20.0, task_success=True)
    assert set(buf.episodes[:, 0].tolist()).isdisjoint({0, 1})


def test_missing_or_nan_values_are_counted_not_rewarded():
    buf = _buffer(gamma_b=1.0)
    _episode(buf, 1, rul=10.0, task_success=True)
    _episode(buf, 1, rul=30.0, task_success=True)
    _episode(buf, 2, rul=math.nan, task_success=True, rul_error='contact off the tool')
    _episode(buf, 1, task_success=True)
    assert buf.failed_values == 2 and buf.episodes_ended == 4
    assert _rewards(buf, [2, 3, 4]) == pytest.approx([-1, -1, -1])


def test_static_and_baseline_rewards():
    static = _buffer(gamma_b=0.5, life_reward='static')
    _episode(static, 2, rul=4.0, task_success=True)
    assert _rewards(static, [0, 1]) == pytest.approx([-1 + 0.5 * 0.75, -1 + 0.75])
    base = _buffer(life_reward='none')
    _episode(base, 2, rul=4.0, task_success=True)
    assert _rewards(base, [0, 1]) == pytest.approx([-1, -1])
    with pytest.raises(ValueError):
        _buffer(life_reward='bonus')


def test_the_ema_moves_after_every_episode_worked_by_hand():
    """Paper, eq. smooth_bound and Algorithm 1: the bounds step after failures too."""
    arn = AdaptiveRewardNormalizer(ArnConfig(beta=0.0, alpha_s=0.2))
    arn.end_episode(10.0)                     # D = [10]: raw bounds (10, 10)
    arn.end_episode(None)                     # failed: D unchanged, eta_hat (10, 10)
    assert (arn.lower, arn.upper) == (10.0, 10.0)
    arn.end_episode(20.0)                     # D = [10, 20]: eta_hat (10, 20)
    assert arn.lower == pytest.approx(10.0) and arn.upper == pytest.approx(12.0)
    arn.end_episode(None)                     # 0.2 * 20 + 0.8 * 12
    assert arn.upper == pytest.approx(13.6) and list(arn.history) == [10.0, 20.0]
    arn.end_episode(None)                     # 0.2 * 20 + 0.8 * 13.6
    assert arn.upper == pytest.approx(14.88) and arn.updates == 5
    empty = AdaptiveRewardNormalizer()
    empty.end_episode(None)                   # no success yet: no bounds to move
    assert empty.lower is None and empty.updates == 0


def test_the_buffer_steps_the_ema_after_a_failed_episode():
    buf = _buffer(gamma_b=1.0, arn=ArnConfig(beta=0.0, alpha_s=0.2))
    _episode(buf, 1, rul=10.0, task_success=True)
    _episode(buf, 1, rul=20.0, task_success=True)                # upper 12
    _episode(buf, 2, rul=50.0, task_success=False)               # upper 13.6, D unchanged
    assert buf.normalizer.upper == pytest.approx(13.6)
    assert list(buf.normalizer.history) == [10.0, 20.0]


def test_a_bad_data_step_is_not_stored_and_ends_its_episode_as_failed():
    buf = _buffer(gamma_b=1.0)
    _episode(buf, 1, rul=10.0, task_success=True)
    _episode(buf, 1, rul=30.0, task_success=True)                # bounds (10, 30)
    buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([-1.0]),
            np.array([False]), [{}])                             # episode 2, t = 0
    size = buf.size()
    buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([0.0]),
            np.array([True]), [{'bad_data': 'episode 2: non-finite observation',
                                'TimeLimit.truncated': True}])
    assert buf.size() == size and buf.bad_steps == 1             # nothing stored
    _episode(buf, 2, rul=30.0, task_success=True)                # episode 3: its own id
    assert buf.steps[3:5, 0].tolist() == [0, 1]
    assert buf.episodes[3, 0] != buf.episodes[2, 0]
    r = _rewards(buf, [2, 3, 4])
    assert r == pytest.approx([-1, -1 + 1, -1 + 1])              # episode 2: no R_life


def test_a_cut_episode_gets_no_life_reward_and_the_next_starts_at_zero():
    buf = _buffer(gamma_b=0.5)
    _episode(buf, 1, rul=10.0, task_success=True)
    _episode(buf, 1, rul=30.0, task_success=True)
    for _ in range(3):                                           # cut after 3 steps
        buf.add(np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 1)), np.array([-1.0]),
                np.array([False]), [{}])
    assert buf.cut_running_episodes() == 1 and buf.cut_episodes == 1
    _episode(buf, 2, rul=30.0, task_success=True)
    assert buf.steps[5:7, 0].tolist() == [0, 1]
    assert len(set(buf.episodes[2:5, 0])) == 1 and buf.episodes[5, 0] != buf.episodes[4, 0]
    r = _rewards(buf, range(2, 7))
    assert r == pytest.approx([-1, -1, -1, -1 + 0.5, -1 + 1.0])
    assert (buf.normalizer.lower, buf.normalizer.upper) == (10.0, 30.0)


@pytest.mark.parametrize('timeouts', [True, False])
def test_the_sample_is_sb3s_own_but_for_the_life_reward(timeouts):
    """Same transitions in SB3's ReplayBuffer and ours, same seed: the same batch."""
    from stable_baselines3.common.buffers import ReplayBuffer
    rng = np.random.default_rng(3)
    obs = gym.spaces.Box(-1, 1, (2,), np.float32)
    act = gym.spaces.Box(-1, 1, (1,), np.float32)
    theirs = ReplayBuffer(64, obs, act, device='cpu', handle_timeout_termination=timeouts)
    ours = _buffer(64, gamma_b=0.5, handle_timeout_termination=timeouts)
    for e in range(12):
        n = int(rng.integers(1, 5))
        for t in range(n):
            o, o2 = rng.normal(size=(1, 2)), rng.normal(size=(1, 2))
            a, r = rng.uniform(-1, 1, (1, 1)), rng.normal(size=1)
            done = np.array([t == n - 1])
            info = {'TimeLimit.truncated': bool(done[0] and e % 3 == 0)}
            if done[0]:
                info.update(rul=float(rng.uniform(1, 100)), task_success=e % 2 == 0)
            theirs.add(o, o2, a, r, done, [info])
            ours.add(o, o2, a, r, done, [info])
    np.random.seed(11)
    a = theirs.sample(32)
    np.random.seed(11)
    b = ours.sample(32)
    for field in ('observations', 'actions', 'next_observations', 'dones'):
        assert np.array_equal(getattr(a, field).numpy(), getattr(b, field).numpy()), field
    np.random.seed(11)
    inds = np.random.randint(0, theirs.pos, size=32)
    life = ours.life_rewards(inds, np.zeros(32, dtype=np.int64))
    assert np.any(life != 0)
    expected = (theirs.rewards[inds, 0] + life).astype(np.float32)
    assert np.array_equal(b.rewards.numpy().ravel(), expected)


def test_more_than_one_env_is_refused_with_the_reason():
    obs = gym.spaces.Box(-1, 1, (2,), np.float32)
    act = gym.spaces.Box(-1, 1, (1,), np.float32)
    with pytest.raises(ValueError, match='one env'):
        LifespanReplayBuffer(16, obs, act, device='cpu', n_envs=2)


def test_ours_damage_rewards_every_episode_by_its_damage_worked_by_hand():
    """
    Check ours_damage's reward on every ended episode, success or not, unclipped.

    R_dmg = 1{success} - p D / D_upper, D = 1 / (RUL + 1), p the recent success share;
    the bound from the damages of the episodes that loaded the tool (RUL below the cap),
    success or not.
    """
    buf = _buffer(gamma_b=0.5, life_reward='damage', untouched_rul=1e12)
    _episode(buf, 2, rul=9.0, task_success=True)        # D = 0.1: bounds (0.1, 0.1)
    _episode(buf, 2, rul=3.0, task_success=False)       # D = 0.25: bounds (0.1, 0.25)
    _episode(buf, 2, rul=1e12, task_success=False)      # touched nothing: no bound moves
    # beta = 0, alpha_s = 1: the bounds are the min and max of the damages that count
    assert (buf.normalizer.lower, buf.normalizer.upper) == pytest.approx((0.1, 0.25))
    _episode(buf, 2, rul=-0.5, task_success=False)      # broke the tool: D = 2
    assert (buf.normalizer.lower, buf.normalizer.upper) == pytest.approx((0.1, 2.0))
    _episode(buf, 2, rul=19.0, task_success=True)       # D = 0.05
    r = _rewards(buf, range(10))
    assert list(buf.recent_success) == [True, False, False, False, True]
    # p = 2 / 5, D_upper = 2: R_dmg = 1 - 0.4 x (0.05, 0.125, 5e-13, 1, 0.025) for the
    # successes, minus only for the failures; weights 0.5^(1 - t), task reward -1 per step
    dmg = [0.98, -0.05, -2e-13, -0.4, 0.99]
    expect = []
    for d in dmg:
        expect += [-1 + 0.5 * d, -1 + d]
    assert r == pytest.approx(expect, rel=1e-6)
    # the gentler success earns more; touching nothing earns nothing; a failure pays for
    # its damage, the breaking one the most
    assert r[7] < r[3] < r[5] < r[1] < r[9]


def test_ours_damage_is_not_saturated_by_a_breaking_execution():
    buf = _buffer(size=64, gamma_b=1.0, life_reward='damage',
                  arn=ArnConfig(beta=5.0, alpha_s=0.2))
    for _ in range(60):
        _episode(buf, 1, rul=999.0, task_success=True)   # D = 1e-3
    _episode(buf, 1, rul=1.0, task_success=True)         # D = 0.5
    _episode(buf, 1, rul=-0.99, task_success=True)       # D = 100: the tool breaks
    hi = buf.normalizer.upper
    # the 95th percentile of 62 damages, 60 of them 1e-3, is 1e-3 (EMA of equal values)
    assert hi == pytest.approx(1e-3)
    r = _rewards(buf, [0, 60, 61]) + 1.0                 # life reward (task -1 each)
    assert r[0] == pytest.approx(0.0, abs=1e-5)          # 1 - 1e-3 / 1e-3
    # in proportion to the damage: no saturation
    assert r[1] == pytest.approx(1 - 0.5 / 1e-3, rel=1e-5)
    assert r[2] == pytest.approx(1 - 100 / 1e-3, rel=1e-5)


def test_a_buffer_pickled_before_ours_damage_fields_resumes_with_their_defaults():
    """A checkpoint's buffer written before untouched_rul and recent_success existed."""
    import pickle
    buf = _buffer(life_reward='damage', untouched_rul=1e12)
    _episode(buf, 2, rul=9.0, task_success=True)
    state = dict(buf.__dict__)
    del state['untouched_rul'], state['recent_success']
    old = LifespanReplayBuffer.__new__(LifespanReplayBuffer)
    old.__dict__.update(state)
    again = pickle.loads(pickle.dumps(old))
    assert again.untouched_rul is None and list(again.recent_success) == []
    _episode(again, 2, rul=3.0, task_success=False)      # ends an episode: no AttributeError
    assert list(again.recent_success) == [False]
    same = pickle.loads(pickle.dumps(buf))                # a current one keeps its fields
    assert same.untouched_rul == 1e12 and list(same.recent_success) == [True]


def test_ours_damage_config():
    from lifespan_policy.train import buffer_kwargs, TrainConfig
    kw = buffer_kwargs(TrainConfig(method='ours_damage'))
    assert kw['life_reward'] == 'damage' and kw['value_key'] == 'rul'
    with pytest.raises(ValueError, match='linear'):
        TrainConfig(method='ours_damage', arn_mode='log')
