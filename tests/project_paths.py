"""Paths of the repository, for tests."""

import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[1]
SRC = ROOT / 'ros_ws' / 'src'
INSTALL = ROOT / 'ros_ws' / 'install'
