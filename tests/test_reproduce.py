"""
lifespan-reproduce on a tiny grid: the local pool, then a local Ray instance, resumable.

Two runs (ours and baseline on Object-Moving Tool1, a few hundred steps, 3 evaluation
trials) go through the local pool; a second call skips them. Two more go through Ray
(``ray.init(num_cpus=2)``: ``local_mode`` no longer exists), each a task in a fresh worker
process, and their evaluations are gathered into the same folder. The report puts the
factor beside the paper's.
"""

import json
import os

from lifespan_bringup_py import reproduce
from lifespan_policy.train import TrainConfig
import numpy as np
import pytest


def _tiny(seed, methods=('ours', 'baseline')):
    return reproduce.paper_grid(seeds=seed + 1, om_timesteps=150, om_tools=('tool1',),
                                om_methods=methods, door_tools=())[-len(methods):]


def test_the_paper_grid_has_every_run_once():
    runs = reproduce.paper_grid()
    names = [r.name for r in runs]
    assert len(names) == len(set(names)) == 3 * (4 * 4 + 2 * 2)
    assert runs[0].seed == 0 and runs[-1].seed == 2         # seed by seed
    door = [r for r in runs if r.task == 'door_opening']
    assert all('--episodes' in r.train_args() for r in door)
    with pytest.raises(ValueError, match='seeds'):
        reproduce.paper_grid(seeds=0)


def test_door_task_overrides_and_an_episode_budget_name_and_reach_the_runs():
    runs = reproduce.paper_grid(seeds=1, door_env=('success_extra=6',), om_episodes=2500)
    door = [r for r in runs if r.task == 'door_opening']
    om = [r for r in runs if r.task == 'object_moving']
    assert all(r.name.endswith('_success_extra6_s0') for r in door)
    assert all(r.train_args()[-2:] == ['--env', 'success_extra=6'] for r in door)
    assert all('--env' not in r.train_args() and r.train_args()[-2:] == ['--episodes', '2500']
               for r in om)
    for bad in ('success_extra', '=6', 'success_extra='):
        with pytest.raises(ValueError, match='FIELD=VALUE'):
            reproduce.env_variant((bad,))
    with pytest.raises(SystemExit) as stop:                 # argparse's usage error
        reproduce.main(['--door-env', 'nonsense', '--list'])
    assert stop.value.code == 2


def test_another_minibatch_names_every_run_and_never_shares_a_report_with_the_papers():
    runs = reproduce.paper_grid(seeds=1, door_env=('success_extra=6',), batch_size=256)
    om = [r for r in runs if r.task == 'object_moving']
    door = [r for r in runs if r.task == 'door_opening']
    assert all(r.name.endswith('_b256_s0') and r.train_args()[-2:] == ['--batch-size', '256']
               for r in om)
    assert all(r.name.endswith('_success_extra6_b256_s0') for r in door)
    assert all(r.train_args()[-4:] == ['--env', 'success_extra=6', '--batch-size', '256']
               for r in door)
    paper = reproduce.paper_grid(seeds=1, batch_size=32)
    assert all('--batch-size' not in r.train_args() and r.variant == ('', ()) for r in paper)
    with pytest.raises(ValueError, match='batch_size'):
        reproduce.paper_grid(batch_size=0)
    from lifespan_policy.report import group
    config = {'task': 'object_moving', 'tool': 'tool3', 'method': 'baseline', 'seed': 1,
              'batch_size': 32}
    with pytest.raises(ValueError, match='tool3 baseline seed 1 .they differ in batch_size'):
        group([{'config': config}, {'config': dict(config, batch_size=256)}])
    assert list(group([{'config': config}, {'config': dict(config, seed=2)}])[
        ('object_moving', 'tool3')]['baseline']) == [1, 2]


def test_another_step_or_polyak_factor_names_the_runs_after_it():
    runs = reproduce.paper_grid(seeds=1, learning_rate=1e-4, tau=0.001)
    assert runs and all(
        r.name.endswith('_lr0.0001_tau0.001_s0')
        and r.train_args()[-4:] == ['--learning-rate', '0.0001', '--tau', '0.001']
        for r in runs if r.task == 'object_moving')
    assert reproduce.sac_variant(256, 1e-4) == (
        'b256_lr0.0001', ('--batch-size', '256', '--learning-rate', '0.0001'))
    assert reproduce.sac_variant() == ('', ())
    assert reproduce.sac_variant(learning_rate=TrainConfig.learning_rate,
                                 tau=TrainConfig.tau) == ('', ())
    for kwargs, field in (({'learning_rate': 0.0}, 'learning_rate'),
                          ({'learning_rate': float('nan')}, 'learning_rate'),
                          ({'tau': 1.5}, 'tau'), ({'tau': -0.1}, 'tau')):
        with pytest.raises(ValueError, match=field):
            reproduce.paper_grid(**kwargs)
    with pytest.raises(SystemExit) as stop:
        reproduce.main(['--tau', '0', '--list'])
    assert stop.value.code == 2


def test_the_object_moving_time_limit_names_its_runs_and_leaves_the_door_alone():
    runs = reproduce.paper_grid(seeds=1, om_time_limit='terminal')
    om = [r for r in runs if r.task == 'object_moving']
    door = [r for r in runs if r.task == 'door_opening']
    assert om and all(r.name.endswith('_tlterminal_s0')
                      and r.train_args()[-2:] == ['--time-limit', 'terminal'] for r in om)
    assert door and all('tl' not in r.name and '--time-limit' not in r.train_args()
                        for r in door)
    assert reproduce.sac_variant(256, time_limit='bootstrap') == (
        'b256_tlbootstrap', ('--batch-size', '256', '--time-limit', 'bootstrap'))
    with pytest.raises(ValueError, match='time_limit'):
        reproduce.paper_grid(om_time_limit='sometimes')
    runs = reproduce.paper_grid(seeds=1, target_entropy=-5)
    assert runs and all(r.name.endswith('_te-5.0_s0')
                        and r.train_args()[-2:] == ['--target-entropy', '-5.0'] for r in runs)
    with pytest.raises(ValueError, match='target_entropy'):
        reproduce.paper_grid(target_entropy=float('nan'))
    with pytest.raises(SystemExit) as stop:
        reproduce.main(['--om-time-limit', 'sometimes', '--list'])
    assert stop.value.code == 2


def test_local_pool_then_resume(tmp_path):
    runs = _tiny(0)
    lines = []
    results = reproduce.run_local(runs, tmp_path, workers=2, trials=3, log=lines.append)
    assert sorted(r['status'] for r in results) == ['done', 'done'], lines
    for run in runs:
        report = json.loads((tmp_path / 'eval' / ('%s.json' % run.name)).read_text())
        assert report['summary']['trials'] == 3
        assert report['config']['method'] == run.method
    again = reproduce.run_local(runs, tmp_path, workers=2, trials=3, log=lines.append)
    assert all(r['status'] == 'done' for r in again)
    for run in runs:                          # trained once: one 'finished' in the log
        assert (tmp_path / run.name / 'train.log').read_text().count('finished') == 1
    paper = reproduce.write_reports(tmp_path).read_text()
    assert '| tool1 |' in paper and '1.33-8.01x' in paper and '4.61×' in paper
    assert (tmp_path / 'report' / 'rul_bars.png').stat().st_size > 0
    # Carried to another machine as its evaluations and episode logs only: nothing retrains.
    moved = tmp_path / 'moved'
    for run in runs:
        for rel in ('eval/%s.json' % run.name, '%s/episodes.csv' % run.name):
            (moved / rel).parent.mkdir(parents=True, exist_ok=True)
            (moved / rel).write_text((tmp_path / rel).read_text())
    carried = reproduce.run_local(runs, moved, workers=2, trials=3, log=lines.append)
    assert all(r['status'] == 'done' for r in carried)
    assert not any((moved / run.name / 'train.log').exists() for run in runs)
    assert reproduce.write_reports(moved).read_text() == paper


def test_ray_tasks_in_fresh_workers_gathered_into_one_folder(tmp_path):
    ray = pytest.importorskip('ray')
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        runs = _tiny(1)
        lines = []
        results = reproduce.run_ray(runs, tmp_path, trials=3, log=lines.append)
        assert sorted(r['status'] for r in results) == ['done', 'done'], lines

        @ray.remote(num_cpus=1, max_calls=1)
        def pid():
            return os.getpid()
        assert len(set(ray.get([pid.remote() for _ in range(3)]))) == 3   # not reused
    finally:
        ray.shutdown()
    for run in runs:
        assert (tmp_path / 'eval' / ('%s.json' % run.name)).is_file()
        assert (tmp_path / run.name / 'episodes.csv').is_file()


def test_the_convergence_rule_sets_apart_seeds_where_a_method_did_not_converge():
    """A factor is comparable only where both methods reach 90% success on the seed."""
    def run(rul, success):
        return {'rul_mean': rul, 'rul_mean_success': rul, 'success_rate': success}
    ours = {0: run(400.0, 0.97), 1: run(90.0, 0.95), 2: run(50.0, 0.60)}
    baseline = {0: run(100.0, 0.92), 1: run(10.0, 0.99), 2: run(5.0, 1.00)}
    runs = {('object_moving', 'tool1', 'ours'): ours,
            ('object_moving', 'tool1', 'baseline'): baseline}
    split = reproduce.comparable_factor(runs, 'object_moving', 'tool1', 'ours')
    assert split['comparable'] == [(0, 4.0), (1, 9.0)]
    assert split['apart'] == [(2, 10.0, 0.60, 1.00)]
    paper = reproduce.paper_markdown(runs)
    row = [line for line in paper.splitlines() if line.startswith('| tool1 |')][0]
    assert '6× geometric mean (s0 4, s1 9; 2 seed(s))' in row       # sqrt(4 * 9) = 6
    assert 's2 10× (success 0.60 / 1.00)' in row
    assert '| 7.11× geometric mean (4, 9, 10; 3 seeds) |' in row   # (4 * 9 * 10)^(1/3)
    assert '| tool1 | 4.61× | not run |' in paper                     # the door: not run
    runs[('object_moving', 'tool1', 'ours')][0]['success_rate'] = 0.5
    runs[('object_moving', 'tool1', 'ours')][1]['success_rate'] = 0.5
    assert 'none (no seed where both reach 90%)' in reproduce.paper_markdown(runs)
    assert 'log normalisation' not in reproduce.paper_markdown(runs)
    # Runs of ours with log ARN (labelled ours_log) get a Q1 table of their own.
    runs[('object_moving', 'tool1', 'ours_log')] = {0: run(300.0, 0.96), 1: run(20.0, 0.85)}
    log = reproduce.paper_markdown(runs).split('## Q1 with the log normalisation')[1]
    row = [line for line in log.splitlines() if line.startswith('| tool1 |')][0]
    assert row.startswith('| tool1 | 3× geometric mean (s0 3; 1 seed(s)) | s1 2× (success '
                          '0.85 / 0.99) |') and row.endswith('| 0.91 | 0.97 |')


def test_the_static_and_torque_tables_follow_the_convergence_rule_too():
    """Torque at 85% success on its only seed: its factors are set apart, static's is not."""
    def run(rul, success=1.0):
        return {'rul_mean': rul, 'rul_mean_success': rul, 'success_rate': success}
    runs = {('object_moving', 'tool1', 'ours'): {0: run(3000.0)},
            ('object_moving', 'tool1', 'baseline'): {0: run(6.0)},
            ('object_moving', 'tool1', 'static'): {0: run(60.0)},
            ('object_moving', 'tool1', 'torque'): {0: run(24.0, 0.85)}}
    paper = reproduce.paper_markdown(runs)
    q2 = paper.split('## Q2')[1].split('## Q3')[0]
    q3 = paper.split('## Q3')[1].split('## Q4')[0]
    assert '| tool1 | 50× geometric mean (s0 50; 1 seed(s)) | 1.00 |' in q2
    assert ('| tool1 | none (no seed where both reach 90%); apart: s0 4× (success 0.85 / 1.00) '
            '| none (no seed where both reach 90%); apart: s0 125× (success 1.00 / 0.85) '
            '| 0.85 |') in q3


def test_the_life_factor_stays_defined_where_a_tool_breaks_in_its_first_execution():
    """A mean RUL <= 0 leaves the RUL factor undefined; the life 1/D = RUL + 1 is not."""
    def run(rul):
        return {'rul_mean': rul, 'rul_mean_success': rul, 'success_rate': 1.0}
    runs = {('door_opening', 'tool2', 'ours'): {0: run(607.0), 1: run(311.0)},
            ('door_opening', 'tool2', 'baseline'): {0: run(-0.28), 1: run(15.0)}}
    assert 'undefined' in reproduce.paired_factor(runs, 'door_opening', 'tool2', 'ours')['why']
    life = reproduce.paired_factor(runs, 'door_opening', 'tool2', 'ours', life=True)
    assert life['factors'] == pytest.approx([608.0 / 0.72, 312.0 / 16.0])
    row = [line for line in reproduce.paper_markdown(runs).splitlines()
           if line.startswith('| tool2 | 6.49× |')][0]
    assert '%.3g× geometric mean' % np.sqrt(608.0 / 0.72 * 312.0 / 16.0) in row   # 128x
    runs[('door_opening', 'tool2', 'baseline')][1]['rul_mean'] = -0.5
    row = [line for line in reproduce.paper_markdown(runs).splitlines()
           if line.startswith('| tool2 | 6.49× |')][0]
    assert 'none defined (where both reach 90%, a mean RUL <= 0)' in row


def test_the_log_normalisation_names_only_the_runs_it_changes():
    runs = reproduce.paper_grid(seeds=1, om_time_limit='terminal', arn_mode='log')
    changed = [r for r in runs if r.method in ('ours', 'torque')]
    others = [r for r in runs if r.method not in ('ours', 'torque')]
    assert changed and all('_arnlog_s0' in r.name
                           and r.train_args()[-2:] == ['--arn-mode', 'log'] for r in changed)
    assert [r.name for r in changed if r.task == 'object_moving'][0] == (
        'object_moving_tool1_ours_tlterminal_arnlog_s0')
    assert others and all('arn' not in r.name and '--arn-mode' not in r.train_args()
                          for r in others)
    paper = {r.name for r in reproduce.paper_grid(seeds=1, om_time_limit='terminal')}
    assert {r.name for r in others} <= paper
    with pytest.raises(ValueError, match='arn_mode'):
        reproduce.paper_grid(arn_mode='sqrt')
    with pytest.raises(SystemExit) as stop:
        reproduce.main(['--arn-mode', 'sqrt', '--list'])
    assert stop.value.code == 2


def test_the_elapsed_time_names_the_object_moving_runs_and_leaves_the_door_alone():
    runs = reproduce.paper_grid(seeds=1, om_time_limit='terminal', om_observe_time=True)
    om = [r for r in runs if r.task == 'object_moving']
    door = [r for r in runs if r.task == 'door_opening']
    assert om and all(r.name.endswith('_tlterminal_tobs_s0')
                      and r.train_args()[-1] == '--observe-time' for r in om)
    assert door and all('tobs' not in r.name and '--observe-time' not in r.train_args()
                        for r in door)
    listed = reproduce.main(['--om-observe-time', '--list', '--only', '*tool1_ours*'])
    assert listed == 0


def test_methods_replace_the_papers_in_both_tasks_and_keep_the_names():
    methods = reproduce.grid_methods('ours, baseline,ours_damage')
    runs = reproduce.paper_grid(seeds=1, **methods)
    assert [r.name for r in runs if r.tool == 'tool1'] == [
        'object_moving_tool1_ours_s0', 'object_moving_tool1_baseline_s0',
        'object_moving_tool1_ours_damage_s0', 'door_opening_tool1_ours_s0',
        'door_opening_tool1_baseline_s0', 'door_opening_tool1_ours_damage_s0']
    paper = {r.name for r in reproduce.paper_grid(seeds=1)}
    assert {r.name for r in runs if r.method != 'ours_damage'} <= paper
    for bad in ('ours,nosuch', '', 'ours,ours'):
        with pytest.raises(ValueError, match='--methods'):
            reproduce.grid_methods(bad)
    with pytest.raises(SystemExit) as stop:
        reproduce.main(['--methods', 'ours,nosuch', '--list'])
    assert stop.value.code == 2


def test_both_metrics_table_gives_the_factors_by_mean_rul_and_by_life():
    """Hand-made summaries: the factors by the mean RUL and by L, per seed and pooled."""
    def run(rul, life, success=1.0):
        return {'rul_mean': rul, 'life_executions': life, 'success_rate': success}
    om = 'object_moving'
    runs = {(om, 'tool4', 'ours'): {0: run(1e5, 1e-8), 1: run(4e4, 4.0)},
            (om, 'tool4', 'baseline'): {0: run(10.0, 100.0), 1: run(10.0, 100.0)},
            (om, 'tool4', 'ours_damage'): {0: run(100.0, 400.0, 0.95),
                                           1: run(40.0, 900.0, 0.91)}}
    paper = reproduce.paper_markdown(runs)
    section = paper.split('## Both metrics')[1]
    row = [line for line in section.splitlines() if line.startswith('| tool4 |')][0]
    cells = [c.strip() for c in row.strip('|').split('|')]
    assert cells[1] == '6.32e+03× geometric mean (1e+04, 4e+03; 2 seeds)'   # sqrt(4e7)
    assert cells[2] == '2e-06× geometric mean (1e-10, 0.04; 2 seeds)'      # sqrt(4e-12)
    assert cells[3] == '6.32× geometric mean (10, 4; 2 seeds)'
    assert cells[4] == '6× geometric mean (4, 9; 2 seeds)'
    assert cells[5] == '3e+06× geometric mean (4e+10, 225; 2 seeds)'       # sqrt(9e12)
    assert cells[6] == '0.93'
    assert '### door_opening' not in section                  # not run: no table
    del runs[(om, 'tool4', 'ours_damage')]
    assert 'ours_damage' not in reproduce.paper_markdown(runs)
