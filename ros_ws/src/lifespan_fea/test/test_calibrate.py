"""The Basquin curve calibrated from tools that broke: known answers and a file round trip."""

import json
import math

from lifespan_fea.bench import sliding_history
from lifespan_fea.calibrate import anchored_trial, calibrate, FailedTrial, read_trial_log
from lifespan_fea.cli import main as fea_cli
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_tools.tool import load_tool, TOOLS_DIR
import pytest


def _log(path, tool, damages, broken=True):
    lines = [{'trial': {'tool': tool, 'method': 'baseline', 'task': 'object_moving'}}]
    lines += [{'execution': i + 1, 'success': True, 'accumulated_damage': d}
              for i, d in enumerate(damages)]
    if broken:
        lines.append({'broken': '3 task failures in a row'})
    path.write_text(''.join(json.dumps(line) + '\n' for line in lines))
    return path


def test_a_trial_that_broke_at_a_known_damage_gives_back_a(tmp_path, cache_dir):
    """
    Under the fitted a, the executions of a tool that broke sum to damage 1.

    The FEA runs again on a tool file that names the written materials file.
    """
    model = ToolModel.from_id('tool1', cache_dir=cache_dir)
    per_execution = estimate_rul(model, sliding_history()).max_damage
    n = 844
    log = _log(tmp_path / 'trial.jsonl', 'tool1', [per_execution * (k + 1) for k in range(n)])
    out = tmp_path / 'calibrated.yaml'
    assert fea_cli(['calibrate', str(log), '-o', str(out), '--name', 'asa_cal']) == 0
    tool_text = (TOOLS_DIR / 'tool1.yaml').read_text().replace(
        'material: asa', 'material: asa_cal\nmaterials_file: calibrated.yaml')
    tool_file = tmp_path / 'tool1_cal.yaml'
    tool_file.write_text(tool_text)
    tool = load_tool(str(tool_file))
    a0 = load_tool('tool1').material.basquin_a
    assert tool.material.basquin_a == pytest.approx(a0 * per_execution * n, rel=1e-9)
    assert tool.material.basquin_b == load_tool('tool1').material.basquin_b
    calibrated = ToolModel(tool, model.config, cache_dir=cache_dir)
    summed = n * estimate_rul(calibrated, sliding_history()).max_damage
    assert summed == pytest.approx(1.0, rel=0.01)


def test_two_load_levels_fit_a_and_b_of_a_known_curve():
    """Executions to failure from N = a S^-b at two ranges: the fit returns a and b."""
    a_true, b_true = 3e55, 7.0
    a0, b0 = 1e62, 7.0
    trials = []
    for s in (8e6, 8e6, 14e6, 14e6, 20e6):
        n = int(round(a_true * s ** -b_true))
        # One range s per execution, summed under the file's curve (a0, b0).
        trials.append(FailedTrial(n, n * s ** b0 / a0, a0, b0))
    fit = calibrate(trials)
    assert fit.b_fitted and fit.levels == 3
    assert fit.basquin_b == pytest.approx(b_true, rel=1e-3)
    assert fit.basquin_a == pytest.approx(a_true, rel=0.05)
    assert fit.spread_dex < 0.01


def test_one_level_keeps_b_and_reports_the_spread():
    a0, b0 = 1e62, 8.0
    trials = [FailedTrial(1000, d, a0, b0) for d in (0.5, 0.8, 1.25)]
    fit = calibrate(trials)
    assert not fit.b_fitted and fit.basquin_b == b0 and fit.levels == 1
    assert fit.basquin_a == pytest.approx(a0 * (0.5 * 0.8 * 1.25) ** (1 / 3), rel=1e-12)
    logs = [math.log10(d) for d in (0.5, 0.8, 1.25)]
    mean = sum(logs) / 3
    assert fit.spread_dex == pytest.approx(
        math.sqrt(sum((x - mean) ** 2 for x in logs) / 3), rel=1e-9)


def test_bad_trials_are_refused_with_the_reason(tmp_path):
    with pytest.raises(ValueError, match='did not break'):
        read_trial_log(_log(tmp_path / 'a.jsonl', 'tool1', [0.1, 0.2], broken=False),
                       load_tool)
    with pytest.raises(ValueError, match='accumulated damage'):
        read_trial_log(_log(tmp_path / 'b.jsonl', 'tool1', []), load_tool)
    with pytest.raises(ValueError, match='different exponents'):
        calibrate([FailedTrial(10, 0.1, 1e62, 8.0), FailedTrial(10, 0.1, 1e62, 7.0)])
    with pytest.raises(ValueError):
        FailedTrial(0, 0.1, 1e62, 8.0)
    with pytest.raises(ValueError):
        FailedTrial(10, math.nan, 1e62, 8.0)
    with pytest.raises(ValueError, match='no failed trials'):
        calibrate([])
    assert fea_cli(['calibrate', str(tmp_path / 'a.jsonl')]) == 2


def test_an_anchor_measured_elsewhere_scales_the_logs_damage_per_execution(tmp_path):
    """
    Scale a log's damage per execution to an anchor's count (--broke-after N).

    A log of 100 executions, 2e-6 damage each under a = 1e62 (b = 8), for a tool known to
    break after 844: D(844) = 1.688e-3, so a = 1e62 * 1.688e-3.
    """
    log = _log(tmp_path / 'anchor.jsonl', 'tool1_notched', [2e-6 * (k + 1) for k in range(100)],
               broken=False)
    trial = anchored_trial(log, load_tool, 844)
    assert trial.executions == 844
    assert trial.damage == pytest.approx(844 * 2e-6, rel=1e-12)
    assert trial.fitted_a == pytest.approx(1e62 * 1.688e-3, rel=1e-9)
    assert 'broke after 844 elsewhere' in trial.label
    out = tmp_path / 'm.yaml'
    assert fea_cli(['calibrate', str(log), '--broke-after', '844', '--name', 'asa',
                    '-o', str(out)]) == 0
    material = load_tool('tool1_notched', out).material
    assert material.basquin_a == pytest.approx(1.688e59, rel=1e-9)
    assert material.basquin_b == 8.0
    # At that a, the log's executions add 2e-6 / 1.688e-3 each: 844 of them sum to 1.
    assert 844 * 2e-6 * 1e62 / material.basquin_a == pytest.approx(1.0, rel=1e-9)
    with pytest.raises(ValueError, match='integer >= 1'):
        anchored_trial(log, load_tool, 0)
    with pytest.raises(ValueError, match='accumulated damage'):
        anchored_trial(_log(tmp_path / 'none.jsonl', 'tool1', []), load_tool, 844)
    assert fea_cli(['calibrate', str(log), '--broke-after', '0']) == 2
