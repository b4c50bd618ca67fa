"""The evaluation figures and the report against numbers worked by hand."""

import json
import math

from lifespan_policy.evaluate import main as evaluate_main, summarize
from lifespan_policy.report import markdown, tables, write_report
from lifespan_policy.runner import run
from lifespan_policy.train import TrainConfig
import numpy as np
import pytest


def rows(ruls, success=None, measure=None):
    n = len(ruls)
    success = success if success is not None else [True] * n
    measure = measure if measure is not None else [0.04] * n
    return [{'rul': r, 'success': s, 'task_measure': m}
            for r, s, m in zip(ruls, success, measure)]


def test_summary_of_heavy_tailed_ruls_with_refused_and_broken_trials():
    s = summarize(rows([10.0, 1000.0, 100.0, math.nan, -0.5],
                       success=[True, True, False, True, True],
                       measure=[0.01, 0.03, 0.2, 0.02, 0.04]))
    finite = [10.0, 1000.0, 100.0, -0.5]
    assert s['trials'] == 5 and s['success_rate'] == pytest.approx(0.8)
    assert s['rul_mean'] == pytest.approx(np.mean(finite))
    assert s['rul_std'] == pytest.approx(np.std(finite))
    assert s['rul_median'] == pytest.approx(55.0)
    assert s['rul_geomean'] == pytest.approx(100.0)        # (10 * 1000 * 100) ** (1/3)
    assert s['rul_refused'] == 1 and s['broke_in_one_execution'] == 1
    assert s['task_measure_mean'] == pytest.approx(0.06)


def report(method, seed, ruls, success=1.0, arn_mode='linear'):
    s = summarize(rows(ruls))
    s['success_rate'] = success
    return {'run': '%s_s%d' % (method, seed), 'summary': s, 'mean_element_damage': None,
            'config': {'task': 'object_moving', 'tool': 'tool1', 'method': method,
                       'seed': seed, 'arn_mode': arn_mode}}


def test_improvement_factors_are_paired_by_seed():
    reports = [report('baseline', 0, [10.0, 10.0]), report('baseline', 1, [20.0, 20.0]),
               report('ours', 0, [40.0, 40.0], 0.9), report('ours', 1, [40.0, 40.0], 0.95),
               report('ours', 2, [1e6, 1e6]),              # no baseline of seed 2: unpaired
               report('ours', 0, [30.0, 30.0], arn_mode='log')]
    from lifespan_policy.report import group
    t = tables(group(reports))['object_moving/tool1']
    ours = t['improvement_vs_baseline']['ours']
    assert ours['seeds'] == [0, 1]
    assert ours['rul_mean']['mean'] == pytest.approx(3.0)          # 4x and 2x
    assert ours['rul_mean']['std'] == pytest.approx(1.0)
    assert ours['rul_geomean']['mean'] == pytest.approx(3.0)
    assert ours['success_points']['mean'] == pytest.approx(-7.5)
    assert t['improvement_vs_baseline']['ours_log']['rul_mean']['mean'] == pytest.approx(3.0)
    assert t['methods']['ours']['rul_mean']['n'] == 3
    assert '| ours | 2 | 3 ± 1× |' in markdown({'object_moving/tool1': t})


def test_the_bars_state_the_geometric_mean_of_the_per_seed_factors():
    """4x and 2x on two seeds: the bars say 2.83x (the paper table's rule), not 3x."""
    from lifespan_policy.report import _bar_factors, group
    reports = [report('baseline', 0, [10.0, 10.0]), report('baseline', 1, [20.0, 20.0]),
               report('ours', 0, [40.0, 40.0]), report('ours', 1, [40.0, 40.0])]
    lines = _bar_factors(group(reports)[('object_moving', 'tool1')])
    assert lines == ['ours / baseline, mean RUL: 2.83× (geometric mean of 2 seeds)']
    only_ours = group([report('ours', 0, [40.0, 40.0])])[('object_moving', 'tool1')]
    assert _bar_factors(only_ours) == []


def test_the_bars_leave_out_a_seed_where_a_method_did_not_converge():
    """Seed 1's baseline at 50% success: the bars say seed 0's 4x, and count seed 1 apart."""
    from lifespan_policy.report import _bar_factors, group
    reports = [report('baseline', 0, [10.0, 10.0]), report('baseline', 1, [1.0, 1.0], 0.5),
               report('ours', 0, [40.0, 40.0]), report('ours', 1, [40.0, 40.0])]
    lines = _bar_factors(group(reports)[('object_moving', 'tool1')])
    assert lines == ['ours / baseline, mean RUL: 4× (geometric mean of 1 seed)',
                     '(ours / baseline: 1 seed apart: success < 90%)']
    lines = _bar_factors(group(reports[1::2])[('object_moving', 'tool1')])
    assert lines == ['ours / baseline: no factor (1 seed apart: success < 90%)']


def test_evaluate_and_report_of_a_trained_run(tmp_path):
    config = TrainConfig(method='ours', tool='tool1', seed=0, learning_starts=40)
    run(config, 80, tmp_path / 'runs' / 'r0', checkpoint_every=5)
    assert evaluate_main([str(tmp_path / 'runs' / 'r0'), '--trials', '2',
                          '--out', str(tmp_path / 'eval')]) == 0
    r = json.loads((tmp_path / 'eval' / 'r0.json').read_text())
    assert r['config']['method'] == 'ours' and len(r['trials']) == 2
    assert r['summary']['trials'] == 2 and r['trained_timesteps'] == 80
    assert r['mean_element_damage'] is None or len(r['mean_element_damage']) > 100
    write_report(tmp_path / 'eval', tmp_path / 'runs', tmp_path / 'report')
    for name in ('report.json', 'report.md', 'rul_bars.png', 'rul_training.png'):
        assert (tmp_path / 'report' / name).stat().st_size > 0
    assert evaluate_main([str(tmp_path / 'nothing'), '--out', str(tmp_path / 'e2')]) == 2
    # The same run's trials with plate bending: the report says so, the trials match.
    assert r['fea_model'] == 'plane_stress' == r['config']['fea_model']
    assert evaluate_main([str(tmp_path / 'runs' / 'r0'), '--trials', '2', '--fea-model',
                          'plate', '--out', str(tmp_path / 'plate')]) == 0
    p = json.loads((tmp_path / 'plate' / 'r0.json').read_text())
    assert p['fea_model'] == 'plate' and len(p['trials']) == 2
    assert [t['success'] for t in p['trials']] == [t['success'] for t in r['trials']]
    with pytest.raises(ValueError, match='fea_model must be one of'):
        TrainConfig(fea_model='shell')


def test_a_run_that_observes_the_time_is_evaluated_with_it(tmp_path):
    from lifespan_policy.runner import main as train_main
    assert train_main(['--tool', 'tool1', '--method', 'baseline', '--timesteps', '60',
                       '--learning-starts', '40', '--observe-time',
                       '--out', str(tmp_path / 'r0')]) == 0
    assert evaluate_main([str(tmp_path / 'r0'), '--trials', '2',
                          '--out', str(tmp_path / 'eval')]) == 0
    r = json.loads((tmp_path / 'eval' / 'r0.json').read_text())
    assert r['config']['observe_time'] is True and len(r['trials']) == 2
    from lifespan_policy import checkpoint
    sac, _ = checkpoint.load_policy(tmp_path / 'r0' / 'checkpoint.zip')
    assert sac.observation_space.shape == (5,)
