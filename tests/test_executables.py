"""
Every console script a package declares is installed where ``ros2 run`` looks for it.

The declared scripts are read from each package's ``setup.py``, so executables added later
are covered without touching this file. Node executables (names ending in ``_node``) must
start, stay up and stop cleanly on SIGINT; other scripts must answer ``--help``.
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


@pytest.mark.parametrize('package,name', SCRIPTS, ids=['%s/%s' % s for s in SCRIPTS])
def test_console_script_installed_and_runs(package, name, tmp_path):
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
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, 'exit code %s:\n%s' % (proc.returncode, out)
    assert 'Traceback' not in out, out
