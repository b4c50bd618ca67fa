"""
lifespan-demo (the main job behind ``make demo``) end to end on a tiny budget.

Two graphs train at once through lifespan-bringup, both policies are evaluated, and the
report folder holds every file its summary links to. A second call resumes: nothing is
trained again.
"""

import json
import re
import subprocess

from project_paths import ROOT

DEMO = [str(ROOT / 'env' / 'ros2-run'), 'lifespan_bringup_py', 'lifespan-demo']


def test_the_main_job_writes_its_report_and_resumes(tmp_path):
    cmd = DEMO + ['--out', str(tmp_path), '--timesteps', '300', '--trials', '3']
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    summary = tmp_path / 'report' / 'summary.md'
    assert 'Report: %s' % summary in proc.stdout
    text = summary.read_text()
    assert '| success rate |' in text
    assert 'Tool life, ours against baseline' in text or 'No comparable factor' in text
    for image in re.findall(r'\]\(([^)]+\.png)\)', text):
        assert (summary.parent / image).stat().st_size > 10_000, image
    assert {'contact_ours.png', 'contact_baseline.png', 'outcomes.png', 'rul_bars.png',
            'rul_training.png'} <= {p.name for p in summary.parent.iterdir()}
    for method in ('ours', 'baseline'):
        report = json.loads((tmp_path / 'eval' / ('%s.json' % method)).read_text())
        assert report['config']['method'] == method and report['trained_timesteps'] >= 300
        assert report['summary']['trials'] == 3
        log = tmp_path / 'runs' / method / 'train.log'
        assert 'lifespan_bringup_py.bringup' in log.read_text()
        assert '--mode one_process' in log.read_text()          # the default graph
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr[-3000:]
    for method in ('ours', 'baseline'):       # trained once
        assert (tmp_path / 'runs' / method / 'train.log').read_text().count('$ ') == 1


def test_episodes_budget_counts_episodes_and_bad_budgets_are_refused(tmp_path):
    """--episodes: the bar counts a run's episodes; a negative budget is refused."""
    import pytest
    from lifespan_bringup_py import main_job
    run = tmp_path / 'run'
    run.mkdir()
    (run / 'episodes.csv').write_text('episode,timesteps\n1,18\n2,40\n3,61\n')
    assert main_job._progress(run, episodes=2500) == 3
    assert main_job._progress(run, episodes=0) == 61
    assert main_job._progress(tmp_path / 'none', episodes=10) == 0
    for bad in (['--episodes', '-1'], ['--timesteps', '100']):
        with pytest.raises(SystemExit) as exc:
            main_job.main(['--out', str(tmp_path)] + bad)
        assert exc.value.code == 2


def test_the_default_budget_is_the_papers_e_and_a_step_budget_given_alone_is_kept():
    """No budget: E = 2,500 episodes under the step cap; --timesteps alone: steps only."""
    from lifespan_bringup_py import main_job
    default = main_job.parse_args([])
    assert (default.episodes, default.timesteps) == (2500, main_job.EPISODES_STEP_CAP)
    steps = main_job.parse_args(['--timesteps', '15000'])
    assert (steps.episodes, steps.timesteps) == (0, 15000)
    both = main_job.parse_args(['--episodes', '100', '--timesteps', '5000'])
    assert (both.episodes, both.timesteps) == (100, 5000)
    assert default.graph_mode == 'one_process'
    assert main_job.parse_args(['--graph-mode', 'processes']).graph_mode == 'processes'
    import pytest
    with pytest.raises(SystemExit) as exc:
        main_job.parse_args(['--graph-mode', 'threads'])
    assert exc.value.code == 2


def _table(ours_success, baseline_success):
    """Return a report table of the two policies (the fields headline reads)."""
    def figures(success, rul):
        return {key: {'mean': value} for key, value in (
            ('success_rate', success), ('rul_geomean', rul), ('rul_median', rul),
            ('rul_mean', rul), ('task_measure_mean', 0.03), ('broke_in_one_execution', 0))}
    imp = {key: {'mean': 50.0} for key in ('rul_mean', 'rul_median', 'rul_geomean')}
    imp['success_points'] = {'mean': 100 * (ours_success - baseline_success)}
    return {'object_moving/tool1': {
        'methods': {'ours': figures(ours_success, 100.0),
                    'baseline': figures(baseline_success, 2.0)},
        'improvement_vs_baseline': {'ours': imp}}}


def test_the_headline_factor_obeys_the_reports_convergence_rule():
    """Both at >= 90%: the factor is the headline; one below: stated apart, with both rates."""
    from lifespan_bringup_py.main_job import headline
    both = '\n'.join(headline(_table(0.98, 0.90)))
    assert 'Tool life, ours against baseline: **50×** (mean RUL)' in both
    assert 'No comparable factor' not in both
    short = '\n'.join(headline(_table(0.98, 0.78)))
    assert 'Tool life, ours against baseline' not in short
    assert 'No comparable factor: baseline below 90% success (ours 0.98, baseline 0.78)' in short
    assert 'Apart: 50× (mean RUL)' in short and 'success +20 points' in short
    neither = '\n'.join(headline(_table(0.10, 0.00)))
    assert 'ours and baseline below 90%' in neither
