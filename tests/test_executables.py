"""
Every console script a package declares is installed where ``ros2 run`` looks for it.

The declared scripts are read from each package's ``setup.py``, so executables added later
are covered without touching this file. Node executables (names ending in ``_node``) must
start, stay up and stop cleanly on SIGINT and on SIGTERM; other scripts must answer
``--help``.
"""

import ast
import os
import signal
import subprocess
import time

from project_paths import INSTALL, SRC
import pytest


def declared_console_scripts():
    """Return (package, executable) for every console script in every setup.py."""
    found = []
    for setup_py in sorted(SRC.glob('*/setup.py')):
        tree = ast.parse(setup_py.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.keyword) and node.arg == 'entry_points':
                entry_points = ast.literal_eval(node.value)
                for spec in entry_points.get('console_scripts', []):
                    found.append((setup_py.parent.name, spec.split('=')[0].strip()))
    return found


SCRIPTS = declared_console_scripts()


def test_every_package_is_installed():
    for package_xml in SRC.glob('*/package.xml'):
        name = package_xml.parent.name
        marker = INSTALL / name / 'share' / 'ament_index' / 'resource_index' / 'packages'
        assert (marker / name).is_file(), '%s is not installed by colcon' % name
        assert (INSTALL / name / 'share' / name / 'package.xml').is_file()


NODES = [s for s in SCRIPTS if s[1].endswith('_node')]


@pytest.mark.parametrize('package,name', SCRIPTS, ids=['%s/%s' % s for s in SCRIPTS])
def test_console_script_installed_and_runs(package, name, tmp_path):
    run_and_stop(package, name, tmp_path, signal.SIGINT)


@pytest.mark.parametrize('package,name', NODES, ids=['%s/%s' % s for s in NODES])
def test_every_node_stops_cleanly_on_sigterm(package, name, tmp_path):
    """What a process supervisor (systemd, the bringup script) sends."""
    run_and_stop(package, name, tmp_path, signal.SIGTERM)


def run_and_stop(package, name, tmp_path, sig):
    exe = INSTALL / package / 'lib' / package / name
    assert exe.is_file() and os.access(exe, os.X_OK), '%s not installed at %s' % (name, exe)
    env = dict(os.environ, ROS_LOG_DIR=str(tmp_path), HOME=str(tmp_path),
               LIFESPAN_CACHE_DIR=str(tmp_path / 'cache'))
    if not name.endswith('_node'):
        result = subprocess.run([str(exe), '--help'], env=env, capture_output=True,
                                timeout=120, text=True)
        assert result.returncode == 0, result.stderr
        return
    proc = subprocess.Popen([str(exe)], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        time.sleep(8.0)
        assert proc.poll() is None, 'node exited early:\n' + proc.stdout.read()
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, 'exit code %s:\n%s' % (proc.returncode, out)
    assert 'Traceback' not in out, out
