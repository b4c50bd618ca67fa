"""The damage ledger, the lifespan-fea command line and the PNG heat-maps."""

import json
import math

from lifespan_fea.cli import main as cli_main
from lifespan_fea.ledger import DamageLedger, LedgerError
from lifespan_fea.pushes import push_history
from lifespan_fea.rul import estimate_rul, ToolModel
from lifespan_tools.history import load_history, save_history
import numpy as np
import pytest


@pytest.fixture(scope='module')
def side_push(tool1_model):
    return push_history(tool1_model.tool, 'side', peak_force_n=20.0, n_samples=120)


def test_ledger_accumulates_and_survives_reload(tool1_model, side_push, tmp_path):
    path = tmp_path / 'ledger.json'
    one = estimate_rul(tool1_model, side_push, full_map=True)
    ledger = DamageLedger(path, tool1_model)
    for _ in range(3):
        state = ledger.record(side_push)
    assert state.executions == 3
    assert state.accumulated_damage == pytest.approx(3 * one.max_damage, rel=1e-12)
    assert state.executions_left == pytest.approx((1 - 3 * one.max_damage) / one.max_damage,
                                                  rel=1e-9)
    assert state.weakest_point == pytest.approx(one.weakest_point)
    again = DamageLedger(path, tool1_model).state()
    assert again.executions == 3 and again.executions_left == pytest.approx(
        state.executions_left)
    assert not list(tmp_path.glob('*.tmp')), 'temporary files left behind'


def test_a_repeated_execution_id_is_counted_once_across_reloads(tool1_model, side_push,
                                                                tmp_path):
    """A trial killed between the ledger and its log repeats the record on resume."""
    path = tmp_path / 'ledger.json'
    one = estimate_rul(tool1_model, side_push, full_map=True)
    ledger = DamageLedger(path, tool1_model)
    for execution in (1, 2, 3):
        ledger.record(side_push, execution_id=execution)
    again = DamageLedger(path, tool1_model)              # the node restarted
    assert again.recorded(3) and not again.recorded(4) and not again.recorded(0)
    state = again.record(side_push, execution_id=3)      # the repeat
    assert state.executions == 3
    assert state.accumulated_damage == pytest.approx(3 * one.max_damage, rel=1e-12)
    assert again.record(side_push, execution_id=4).executions == 4
    assert again.record(side_push).executions == 5       # no id: always added
    ids = [e.get('execution_id') for e in json.loads(path.read_text())['log']]
    assert ids == [1, 2, 3, 4, None]


def test_ledger_refuses_another_tool(tool1_model, side_push, tmp_path, cache_dir):
    path = tmp_path / 'ledger.json'
    DamageLedger(path, tool1_model).record(side_push)
    other = ToolModel.from_id('tool2', cache_dir=cache_dir)
    with pytest.raises(LedgerError, match='belongs to'):
        DamageLedger(path, other)


def test_ledger_breaks(tool1_model, tmp_path):
    heavy = push_history(tool1_model.tool, 'side', peak_force_n=400.0, n_samples=60)
    state = DamageLedger(tmp_path / 'l.json', tool1_model).record(heavy)
    assert state.broken and state.executions_left == 0.0


@pytest.mark.parametrize('suffix', ['.json', '.npz'])
def test_history_files_round_trip(side_push, tmp_path, suffix):
    path = tmp_path / ('h' + suffix)
    save_history(side_push, path)
    back = load_history(path)
    for name in ('time', 'sample', 'point', 'force'):
        assert np.array_equal(getattr(back, name), getattr(side_push, name))


def test_cli_estimate_writes_rul_and_pictures(side_push, tmp_path, cache_dir, capsys):
    history = tmp_path / 'push.json'
    save_history(side_push, history)
    out = tmp_path / 'out'
    rc = cli_main(['estimate', 'tool1', str(history), '-o', str(out),
                   '--cache-dir', str(cache_dir)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['tool'] == 'tool1' and summary['samples'] == 120
    assert math.isfinite(summary['rul']) and summary['rul'] > 0
    for name in ('tool1_stress.png', 'tool1_damage.png', 'tool1_rul.png'):
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 20_000


def test_cli_reports_bad_input(tmp_path, capsys):
    assert cli_main(['show', 'tool99']) == 2
    assert 'unknown tool' in capsys.readouterr().err
    bad = tmp_path / 'bad.json'
    bad.write_text('{"samples": [{"time": 0.0}]}')
    assert cli_main(['estimate', 'tool1', str(bad), '--no-cache']) == 2
    assert 'at least 2' in capsys.readouterr().err


def test_cli_show_draws_the_mesh(tmp_path, capsys):
    out = tmp_path / 'mesh.png'
    assert cli_main(['show', 'tool3', '-o', str(out)]) == 0
    assert out.read_bytes()[:4] == b'\x89PNG' and 'tool3:' in capsys.readouterr().out
