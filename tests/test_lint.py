"""ament-style lint over all of the project's Python: flake8 (99 columns) and pep257."""

import subprocess
import sys

from project_paths import ROOT, SRC


def python_paths():
    paths = [ROOT / 'conftest.py', ROOT / 'tests', ROOT / 'env', ROOT / 'scripts']
    paths += sorted(p for p in SRC.iterdir() if (p / 'setup.py').is_file())
    return [str(p) for p in paths if p.exists()]


def test_flake8():
    """Same configuration as Jazzy's ament_flake8 (its plugins are installed too)."""
    result = subprocess.run([sys.executable, '-m', 'ament_flake8.main', *python_paths()],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_pep257():
    """Jazzy's ament_pep257 convention (which checks D213)."""
    result = subprocess.run([sys.executable, '-m', 'ament_pep257.main', *python_paths()],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
