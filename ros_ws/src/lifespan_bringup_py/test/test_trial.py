"""The trial runner's core: failure rules, a log that loses no count, the report."""

import json
import signal
import subprocess
import sys
import time

from lifespan_bringup_py.trial import describe, FailureRule, report, run_trial, summary, \
    TrialLog
import numpy as np
import pytest

CHILD = """
import sys, time
from lifespan_bringup_py.trial import FailureRule, run_trial, TrialLog
log = TrialLog(sys.argv[1], {'task': 'object_moving', 'tool': 'tool1', 'method': 'ours'})
def execute():
    time.sleep(0.004)
    return {'success': True, 'peak_force_n': 10.0, 'steps': 8}
run_trial(execute, log, FailureRule(max_executions=int(sys.argv[2])))
"""


def test_a_trial_killed_again_and_again_loses_and_doubles_no_count(tmp_path):
    path, total = tmp_path / 'trial.jsonl', 2500
    rng = np.random.default_rng(0)
    kills = 0
    for _ in range(6):
        child = subprocess.Popen([sys.executable, '-c', CHILD, str(path), str(total)])
        time.sleep(float(rng.uniform(0.6, 1.6)))
        if child.poll() is None:
            child.send_signal(signal.SIGKILL)
            kills += 1
        child.wait()
    assert kills >= 3
    log = TrialLog(path, {'task': 'object_moving', 'tool': 'tool1', 'method': 'ours'})
    before = len(log.rows)
    run_trial(lambda: {'success': True, 'peak_force_n': 10.0}, log,
              FailureRule(max_executions=total))
    numbers = [r['execution'] for r in TrialLog(path).rows]
    assert numbers == list(range(1, total + 1))
    assert 0 < before < total
    assert TrialLog(path).stopped == 'max_executions (%d) reached' % total
    assert not TrialLog(path).broken


def test_a_torn_last_line_is_not_counted(tmp_path):
    path = tmp_path / 't.jsonl'
    log = TrialLog(path, {'tool': 'tool1'})
    log.add({'execution': 1, 'success': True})
    with open(path, 'a') as fh:
        fh.write('{"execution": 2, "succ')
    again = TrialLog(path)
    assert [r['execution'] for r in again.rows] == [1]
    again.add({'execution': 2, 'success': True})
    assert [json.loads(x)['execution'] for x in path.read_text().splitlines()[1:]] == [1, 2]
    with pytest.raises(ValueError, match='another trial'):
        TrialLog(path, {'tool': 'tool2'})


def test_three_failures_in_a_row_break_the_tool():
    outcomes = iter([True, False, True, False, False, False, True])
    rows = []

    class Log(TrialLog):
        def __init__(self):
            self.rows, self.broken, self.stopped, self.description = rows, '', '', {}
            self.events = []

        def _append(self, entry):
            pass
    s = run_trial(lambda: {'success': next(outcomes)}, Log())
    assert s['executions'] == 6 and s['successful_executions'] == 2
    assert s['broken'] == '3 task failures in a row'


def test_a_wrench_signature_drop_and_the_operator_break_the_tool(tmp_path):
    rule = FailureRule(window=3, drop_fraction=0.5)
    rows = [{'execution': i + 1, 'success': True, 'peak_force_n': f}
            for i, f in enumerate([20, 21, 19, 18, 9, 8, 7])]
    assert rule.broken(rows[:6]) == ''
    assert 'wrench signature drop' in rule.broken(rows)
    asked = []
    op = FailureRule(ask_operator=True)
    failed = [{'execution': 1, 'success': False}]
    assert op.broken(failed, lambda q: asked.append(q) or True).startswith('the operator')
    assert 'execution 1 failed' in asked[0]
    assert op.broken(failed, lambda q: False) == ''
    with pytest.raises(ValueError):
        FailureRule(drop_fraction=1.5)


def test_the_report_puts_the_ledger_prediction_beside_the_count(tmp_path):
    summaries = []
    for k, count in enumerate((10, 14)):
        description = describe(task='object_moving', tool='tool1', method='ours')
        log = TrialLog(tmp_path / ('%d.jsonl' % k), description)
        outcomes = iter([True] * count + [False] * 3)
        s = run_trial(lambda: {'success': next(outcomes)}, log)
        s['predicted_executions_left'] = 2.0
        summaries.append(s)
    table = report(summaries)
    # 10 and 14: mean 12, sample sd sqrt((4 + 4) / 1) = 2.83
    assert '| object_moving | tool1 | ours | 2 | 12.0 ± 2.8 | 14 |' in table


def test_the_report_gives_the_damage_at_failure_and_the_a_that_makes_it_one(tmp_path):
    """Two tools broke after the ledger summed 0.5 and 2.0: a x 0.5 and a x 2.0 fit them."""
    from lifespan_tools.tool import load_tool
    summaries = []
    for k, (count, damage) in enumerate(((10, 0.5), (20, 2.0))):
        log = TrialLog(tmp_path / ('%d.jsonl' % k),
                       describe(task='object_moving', tool='tool1', method='baseline'))
        outcomes = iter([True] * count + [False] * 3)
        n = count + 3
        per = damage / n
        run_trial(lambda: {'success': next(outcomes), 'history': object()}, log,
                  record=lambda history, i: {'accumulated_damage': per * i})
        summaries.append(summary(log))
    a0 = load_tool('tool1').material.basquin_a
    table = report(summaries)
    row = [line for line in table.splitlines() if '| baseline |' in line][0]
    assert '| 1.25 ± 1.1 |' in row                     # sample sd: sqrt(2 x 0.75^2) = 1.06
    # Geometric mean of a0 x 0.5 and a0 x 2.0 is a0; the spread is log10(2) = 0.30 dex.
    assert ('| %.3g (± 0.30 dex) |' % a0) in row


def test_a_stopped_attempts_loads_go_in_the_ledger_under_an_id_of_their_own(tmp_path):
    """An envelope stop is not an execution, but the tool felt it: the ledger gets it."""
    from lifespan_bringup_py.trial import EVENT_ID_BASE
    attempts = iter([{'success': True, 'history': 'h1'},
                     {'event': 'robot_fault', 'message': 'force 93 N', 'history': 'h2'},
                     {'event': 'start_refused', 'message': 'object not put back'},
                     {'success': True, 'history': 'h3'}])
    recorded, recovered = [], []

    def record(history, execution_id):
        recorded.append((history, execution_id))
        return {'accumulated_damage': 0.1 * len(recorded)}
    log = TrialLog(tmp_path / 't.jsonl', describe(task='object_moving', tool='tool1'))
    s = run_trial(lambda: next(attempts), log, FailureRule(max_executions=2), record=record,
                  recover=recovered.append)
    assert recorded == [('h1', 1), ('h2', EVENT_ID_BASE + 1), ('h3', 2)]
    assert [r['execution'] for r in log.rows] == [1, 2]
    assert s['robot_faults'] == 1 and s['refused_starts'] == 1
    again = TrialLog(tmp_path / 't.jsonl')
    assert again.events[0]['accumulated_damage'] == pytest.approx(0.2)
    assert 'history' not in again.events[0]
    assert [e['event'] for e in recovered] == ['robot_fault', 'start_refused']
    # Unattended (the sim): nothing is asked, the next attempt follows.
    attempts2 = iter([{'event': 'robot_fault', 'message': 'x'}, {'success': True}])
    log2 = TrialLog(tmp_path / 'u.jsonl', describe(task='object_moving', tool='tool1'))
    assert run_trial(lambda: next(attempts2), log2, FailureRule(max_executions=1),
                     recover=None)['successful_executions'] == 1


def test_the_report_reads_a_from_the_materials_the_ledger_used(tmp_path, capsys):
    """--report --materials: a broken trial whose ledger summed 0.5 under a = 1e58 fits 5e57."""
    from lifespan_bringup_py.trial_runner import main
    from lifespan_tools.tool import MATERIALS_FILE
    materials = tmp_path / 'm.yaml'
    materials.write_text(MATERIALS_FILE.read_text().replace('basquin_a: 1e62',
                                                            'basquin_a: 1e58'))
    log = TrialLog(tmp_path / 't.jsonl', describe(task='object_moving', tool='tool1',
                                                  method='baseline'))
    log.add({'execution': 1, 'success': True, 'accumulated_damage': 0.5})
    log.close('3 task failures in a row')
    assert main(['--report', str(log.path), '--materials', str(materials)]) == 0
    assert '| 5e+57 (± 0.00 dex) |' in capsys.readouterr().out
    assert main(['--report', str(log.path)]) == 0
    assert '| 5e+61 (± 0.00 dex) |' in capsys.readouterr().out


def test_an_execution_the_ledger_refuses_stops_the_trial_uncounted(tmp_path):
    """A ledger that stops accepting (another tool file) ends the trial; resumable."""
    replies = iter([{'accumulated_damage': 0.1}, {'ledger_error': 'ledger belongs to another'}])
    log = TrialLog(tmp_path / 't.jsonl', describe(task='object_moving', tool='tool1'))
    s = run_trial(lambda: {'success': True, 'history': 'h'}, log,
                  FailureRule(max_executions=5), record=lambda h, i: next(replies))
    assert s['executions'] == 1 and not s['broken']
    assert s['stopped'] == 'the ledger refused execution 2: ledger belongs to another'
    again = TrialLog(tmp_path / 't.jsonl')
    assert [r['execution'] for r in again.rows] == [1] and again.stopped
    s = run_trial(lambda: {'success': True, 'history': 'h'}, again,
                  FailureRule(max_executions=3), record=lambda h, i: {'accumulated_damage': 0.2})
    assert s['executions'] == 3 and s['stopped'] == 'max_executions (3) reached'
