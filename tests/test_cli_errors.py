"""
Every command-line tool answers bad input with one clear line and exit code 2.

Each CLI's ``main`` is called in this process on a bad tool, a bad task, a missing file
and a malformed file (whichever of these it takes). It must return or exit with code 2,
print no traceback, and end its standard error with one line naming the problem: the
tool's own ``<prog>: error: ...`` (lifespan_tools.cli), or argparse's usage and error.
Two of them also run as the installed console scripts ``ros2 run`` starts.
"""

import importlib
import json
import os
import subprocess
import sys

from project_paths import INSTALL
import pytest

#: (module of the main, prog, argv, a word the error line must contain)
CASES = [
    ('lifespan_policy.runner', 'lifespan-train', ['--tool', 'nosuch', '--out', '{tmp}/r'],
     'nosuch'),
    ('lifespan_policy.runner', 'lifespan-train',
     ['--task', 'door_opening', '--tool', 'tool4', '--out', '{tmp}/r'], 'tool4'),
    ('lifespan_policy.runner', 'lifespan-train', ['--task', 'nosuch', '--out', '{tmp}/r'],
     'nosuch'),
    ('lifespan_policy.runner', 'lifespan-train',
     ['--tool', '{tmp}/missing.yaml', '--out', '{tmp}/r'], 'missing.yaml'),
    ('lifespan_policy.runner', 'lifespan-train', ['--tool', '{tmp}/bad.yaml', '--out', '{tmp}/r'],
     'bad.yaml'),
    ('lifespan_fea.cli', 'lifespan-fea', ['estimate', 'nosuch', '{tmp}/history.json'],
     'nosuch'),
    ('lifespan_fea.cli', 'lifespan-fea', ['estimate', 'tool1', '{tmp}/missing.json'],
     'missing.json'),
    ('lifespan_fea.cli', 'lifespan-fea', ['estimate', 'tool1', '{tmp}/nosamples.json'],
     'samples'),
    ('lifespan_fea.cli', 'lifespan-fea', ['estimate', 'tool1', '{tmp}/notjson.json'],
     'notjson.json'),
    ('lifespan_fea.cli', 'lifespan-fea', ['show', '{tmp}/bad.yaml'], 'bad.yaml'),
    ('lifespan_fea.cli', 'lifespan-fea', ['calibrate', '{tmp}/missing.jsonl'], 'missing'),
    ('lifespan_fea.cli', 'lifespan-fea', ['calibrate', '{tmp}/notjson.json'], 'notjson'),
    ('lifespan_policy.evaluate', 'lifespan-evaluate', ['{tmp}/norun', '--out', '{tmp}/e'],
     'norun'),
    ('lifespan_policy.evaluate', 'lifespan-evaluate', ['{tmp}/badrun', '--out', '{tmp}/e'],
     'badrun'),
    ('lifespan_policy.report', 'lifespan-report', ['{tmp}/noeval', '--runs', '{tmp}',
                                                   '--out', '{tmp}/rep'], 'noeval'),
    ('lifespan_policy.report', 'lifespan-report', ['{tmp}/badeval', '--runs', '{tmp}',
                                                   '--out', '{tmp}/rep'], 'badeval'),
    ('lifespan_bringup_py.bringup', 'lifespan-bringup', ['{tmp}/missing.yaml', '--check'],
     'missing.yaml'),
    ('lifespan_bringup_py.bringup', 'lifespan-bringup', ['{tmp}/bad.yaml', '--check'],
     'bad.yaml'),
    ('lifespan_bringup_py.bringup', 'lifespan-bringup', ['{tmp}/tooltask.yaml', '--check'],
     'nosuch'),
    ('lifespan_bringup_py.trial_runner', 'lifespan-trial', ['--report', '{tmp}/missing.jsonl'],
     'missing'),
    ('lifespan_bringup_py.trial_runner', 'lifespan-trial', ['--report', '{tmp}/notjson.json'],
     'notjson'),
    ('lifespan_bringup_py.trial_runner', 'lifespan-trial',
     ['--checkpoint', '{tmp}/missing.zip', '--log', '{tmp}/t.jsonl'], 'missing.zip'),
    ('lifespan_bringup_py.main_job', 'lifespan-demo', ['--trials', '0'], 'trials'),
    ('lifespan_bringup_py.reproduce', 'lifespan-reproduce',
     ['--only', 'object_moving_nosuch_*', '--out', '{tmp}/g', '--list'], 'nosuch'),
    ('lifespan_bringup_py.reproduce', 'lifespan-reproduce',
     ['--door-env', 'nosuch=1', '--out', '{tmp}/g', '--list'], 'nosuch'),
    ('lifespan_bringup_py.keystore', 'lifespan-keystore',
     ['create', '{tmp}/bad.yaml/keys', '--domain-id', '7'], 'bad.yaml'),
    ('lifespan_sim.hardware.calibrate', 'lifespan-calibrate',
     ['--image', '{tmp}/missing.png', '--board', '{tmp}/board.yaml', '--out', '{tmp}/h.json'],
     'missing.png'),
    ('lifespan_sim.hardware.calibrate', 'lifespan-calibrate',
     ['--image', '{tmp}/notjson.json', '--board', '{tmp}/board.yaml', '--out', '{tmp}/h.json'],
     'notjson.json'),
    ('lifespan_sim.hardware.calibrate', 'lifespan-calibrate',
     ['--image', '{tmp}/missing.png', '--board', '{tmp}/bad.yaml', '--out', '{tmp}/h.json'],
     'bad.yaml'),
]


@pytest.fixture
def bad_files(tmp_path):
    """Write the malformed and incomplete files the cases name."""
    (tmp_path / 'bad.yaml').write_text('outline: [1, 2\n  - : ]\n')
    (tmp_path / 'notjson.json').write_text('{"samples": [1, \n')
    (tmp_path / 'nosamples.json').write_text(json.dumps({'steps': []}))
    (tmp_path / 'history.json').write_text(json.dumps({'samples': []}))
    (tmp_path / 'tooltask.yaml').write_text(
        'graph: toy\nmode: one_process\ntask: nosuch\ntool: tool1\nnodes:\n  sim_node: {}\n')
    (tmp_path / 'board.yaml').write_text(
        '0: [[0, 0], [0.1, 0], [0.1, 0.1], [0, 0.1]]\n'
        '1: [[0.5, 0], [0.6, 0], [0.6, 0.1], [0.5, 0.1]]\n'
        '2: [[0.5, 0.5], [0.6, 0.5], [0.6, 0.6], [0.5, 0.6]]\n')
    (tmp_path / 'badrun').mkdir()
    (tmp_path / 'badrun' / 'checkpoint.zip').write_bytes(b'not a zip file')
    (tmp_path / 'badeval').mkdir()
    (tmp_path / 'badeval' / 'run.json').write_text('{"summary": ')
    return tmp_path


def call(module: str, prog: str, argv, capsys, monkeypatch):
    """Run ``module.main(argv)`` as ``prog``; return (exit code, standard error)."""
    main = importlib.import_module(module).main
    monkeypatch.setattr(sys, 'argv', [prog] + list(argv))     # argparse's prog
    try:
        rc = main(argv)
    except SystemExit as exc:
        rc = exc.code
    return rc, capsys.readouterr().err


@pytest.mark.parametrize('module,prog,argv,word', CASES,
                         ids=['%s %s' % (c[1], ' '.join(c[2][:2])) for c in CASES])
def test_bad_input_is_one_line_and_exit_2(module, prog, argv, word, bad_files, capsys,
                                          monkeypatch):
    argv = [a.format(tmp=bad_files) for a in argv]
    rc, err = call(module, prog, argv, capsys, monkeypatch)
    lines = err.strip().splitlines()
    assert rc == 2, (rc, err)
    assert 'Traceback' not in err
    assert lines, 'nothing said on standard error'
    last = lines[-1]
    assert last.startswith(prog), last
    assert word in last, last
    if not lines[0].startswith('usage:'):
        assert len(lines) == 1, err         # the tool's own error: one line


@pytest.mark.parametrize('package,prog,argv,word', [
    ('lifespan_policy', 'lifespan-train', ['--task', 'door_opening', '--tool', 'tool4'],
     'tool4'),
    ('lifespan_fea', 'lifespan-fea', ['estimate', 'tool1', '{tmp}/nosamples.json'],
     'samples'),
])
def test_console_script_says_one_line(package, prog, argv, word, bad_files, tmp_path):
    argv = [a.format(tmp=bad_files) for a in argv]
    if prog == 'lifespan-train':
        argv += ['--out', str(tmp_path / 'run')]
    env = dict(os.environ)
    env.pop('LIFESPAN_TRACEBACK', None)
    exe = INSTALL / package / 'lib' / package / prog      # where ros2 run finds it
    out = subprocess.run([str(exe)] + argv, capture_output=True, text=True, timeout=120,
                         env=env)
    assert out.returncode == 2, out
    assert 'Traceback' not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert lines[-1].startswith(prog + ': error:') and word in lines[-1], out.stderr
    if not lines[0].startswith('usage:'):       # argparse's form, else one line
        assert len(lines) == 1, out.stderr


def test_guard_and_traceback_on_request(monkeypatch, capsys):
    """The guard prints one line and returns 2; LIFESPAN_TRACEBACK=1 lets the error through."""
    from lifespan_tools.cli import command

    @command('toy')
    def main(argv=None):
        return {'a': 1}['samples']
    monkeypatch.delenv('LIFESPAN_TRACEBACK', raising=False)
    assert main() == 2
    assert capsys.readouterr().err == 'toy: error: missing field samples\n'
    monkeypatch.setenv('LIFESPAN_TRACEBACK', '1')
    with pytest.raises(KeyError):
        main()


def test_no_pybullet_banner():
    """Building an env prints nothing of pybullet's (its banner, its argv[0] line)."""
    code = ('from lifespan_sim.door_opening import DoorOpeningEnv\n'
            'DoorOpeningEnv().close()\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert 'pybullet' not in out.stdout + out.stderr and 'argv' not in out.stdout, out


if __name__ == '__main__':
    sys.exit(pytest.main([__file__, '-v']))
