"""A tiny in-process training run of each method: SB3 SAC, the real env, the real FEA."""

from lifespan_fea.rul import ToolModel
from lifespan_policy.train import METHODS, train, TrainConfig
import numpy as np
import pytest


@pytest.fixture(scope='module')
def tool1(tmp_path_factory):
    return ToolModel.from_id('tool1', cache_dir=tmp_path_factory.mktemp('fea'))


@pytest.mark.parametrize('method', METHODS)
def test_a_short_run_trains_and_records_every_episode(method, tool1):
    config = TrainConfig(method=method, learning_starts=20, buffer_size=1000,
                         sac_kwargs={'train_freq': 4})
    sac, rows = train(config, total_timesteps=60, model=tool1)
    buf = sac.replay_buffer
    assert len(rows) >= 2 and buf.episodes_ended == len(rows)
    assert all(np.isfinite(r['rul']) and r['rul'] > 0 for r in rows), rows
    assert all(np.isfinite(r['torque']) for r in rows)
    assert sac.num_timesteps == 60 and buf.size() == 60
    assert buf.life_reward == {'ours': 'arn', 'torque': 'arn', 'static': 'static',
                               'baseline': 'none', 'ours_damage': 'damage'}[method]
    # The buffer's value is the method's: ARN over RULs for ours, over torques for torque.
    successes = [r for r in rows if r['success']]
    if method in ('ours', 'torque'):
        assert buf.normalizer.updates == len(successes)
    if method == 'ours_damage':             # every episode that loaded the tool
        touched = [r for r in rows if r['rul'] < buf.untouched_rul]
        assert buf.untouched_rul == TrainConfig().rul_cap and touched
        assert buf.normalizer.updates == len(touched)
        assert list(buf.normalizer.history) == pytest.approx(
            [1 / (r['rul'] + 1) for r in touched])
    # A sampled batch is finite (the life reward never puts NaN into training).
    batch = buf.sample(32)
    assert np.all(np.isfinite(batch.rewards.numpy()))


def test_unknown_method_or_task_is_refused():
    with pytest.raises(ValueError, match='method'):
        TrainConfig(method='greedy')
    with pytest.raises(ValueError, match='task'):
        TrainConfig(task='juggling')
    assert TrainConfig(task='door_opening').decay == 0.9
    assert TrainConfig().decay == 0.95


def test_env_overrides_from_the_command_line_are_parsed_and_checked():
    from lifespan_policy.runner import env_overrides
    from lifespan_policy.train import TrainConfig
    assert env_overrides(['success_extra=6', 'success_bonus=false', 'tool=tool2',
                          'target_angle_rad=0.5']) == {
        'success_extra': 6, 'success_bonus': False, 'tool': 'tool2', 'target_angle_rad': 0.5}
    with pytest.raises(ValueError, match='FIELD=VALUE'):
        env_overrides(['success_extra'])
    with pytest.raises(ValueError, match='not fields of DoorOpeningConfig'):
        TrainConfig(task='door_opening', env_overrides={'no_such_field': 1})
    with pytest.raises(ValueError, match="'tool'"):
        TrainConfig(task='door_opening', env_overrides={'tool': 'tool2'})
    assert TrainConfig(task='door_opening', env_overrides={'success_extra': 6.0})


@pytest.mark.parametrize('task,name,bootstraps', [
    ('object_moving', 'task', False), ('object_moving', 'bootstrap', True),
    ('door_opening', 'task', False), ('door_opening', 'bootstrap', True)])
def test_the_time_limit_setting_reaches_the_replay_buffer(task, name, bootstraps):
    from lifespan_policy.train import make_env, make_sac, TIME_LIMITS
    config = TrainConfig(task=task, bootstrap_time_limit=TIME_LIMITS[name])
    assert config.time_limit_bootstrap is bootstraps
    env = make_env(config)
    try:
        assert make_sac(config, env).replay_buffer.handle_timeout_termination is bootstraps
    finally:
        env.close()


def test_the_entropy_target_reaches_sac_and_a_bad_one_is_refused(tmp_path, capsys):
    from lifespan_policy.runner import main
    from lifespan_policy.train import make_env, make_sac
    for given, expected in ((None, -2.0), (-5.0, -5.0)):      # None: -dim(action)
        config = TrainConfig(target_entropy=given)
        env = make_env(config)
        try:
            assert make_sac(config, env).target_entropy == expected
        finally:
            env.close()
    for bad in (float('nan'), float('-inf')):
        with pytest.raises(ValueError, match='target_entropy'):
            TrainConfig(target_entropy=bad)
    with pytest.raises(SystemExit) as exit_:
        main(['--out', str(tmp_path / 'run'), '--target-entropy', 'nan'])
    assert exit_.value.code == 2 and 'target_entropy must be finite' in capsys.readouterr().err
    assert not (tmp_path / 'run').exists()


def test_a_bad_time_limit_is_refused_before_any_run(tmp_path, capsys):
    from lifespan_policy.runner import main
    with pytest.raises(SystemExit) as exit_:
        main(['--out', str(tmp_path / 'run'), '--time-limit', 'sometimes'])
    assert exit_.value.code == 2 and '--time-limit' in capsys.readouterr().err
    assert not (tmp_path / 'run').exists()


def test_the_minibatch_reaches_sac_and_bad_sizes_are_refused(tmp_path, capsys):
    from lifespan_policy.runner import main
    from lifespan_policy.train import make_env, make_sac
    config = TrainConfig(batch_size=64, learning_starts=0, learning_rate=1e-4, tau=0.002)
    env = make_env(config)
    try:
        sac = make_sac(config, env)
        assert sac.batch_size == 64 and sac.tau == 0.002
        for optimizer in (sac.actor.optimizer, sac.critic.optimizer, sac.ent_coef_optimizer):
            assert [g['lr'] for g in optimizer.param_groups] == [1e-4]
    finally:
        env.close()
    for field, value in (('batch_size', 0), ('buffer_size', 0), ('learning_starts', -1),
                         ('learning_rate', 0.0), ('learning_rate', float('inf')),
                         ('tau', 0.0), ('tau', 1.01)):
        with pytest.raises(ValueError, match=field):
            TrainConfig(**{field: value})
    with pytest.raises(SystemExit) as exit_:
        main(['--out', str(tmp_path / 'run'), '--batch-size', '0'])
    assert exit_.value.code == 2 and 'batch_size must be >= 1' in capsys.readouterr().err
    assert not (tmp_path / 'run').exists()
