"""
Point the ROS wheels' exported CMake targets at this interpreter's include folders.

The ROS 2 Jazzy wheels were built in a manylinux image, and their exported
``*Export.cmake`` files hard-code ``/opt/python/cp311-cp311/include/python3.11`` and the
numpy include folder under that prefix. CMake then fails on the missing folders when a
``rosidl_generate_interfaces`` package is built. This script rewrites those paths, inside
the virtual environment only, to the folders of the Python and numpy that run it. It is
idempotent: a second run finds nothing to change.
"""

import pathlib
import sys
import sysconfig

import numpy

WHEEL_PREFIX = '/opt/python/cp311-cp311'
WHEEL_PY_INCLUDE = WHEEL_PREFIX + '/include/python3.11'
WHEEL_NUMPY_INCLUDE = WHEEL_PREFIX + '/lib/python3.11/site-packages/numpy/_core/include'


def fix(prefix: pathlib.Path) -> int:
    """Rewrite every CMake file under ``prefix/share`` that names the wheel prefix."""
    py_include = sysconfig.get_paths()['include']
    np_include = numpy.get_include()
    changed = 0
    for path in sorted((prefix / 'share').glob('*/cmake/*.cmake')):
        text = path.read_text()
        if WHEEL_PREFIX not in text:
            continue
        text = text.replace(WHEEL_NUMPY_INCLUDE, np_include)
        text = text.replace(WHEEL_PY_INCLUDE, py_include)
        path.write_text(text)
        changed += 1
    return changed


def main() -> int:
    """Fix the environment this interpreter belongs to and report what changed."""
    prefix = pathlib.Path(sys.prefix)
    changed = fix(prefix)
    left = [str(p) for p in (prefix / 'share').glob('*/cmake/*.cmake')
            if WHEEL_PREFIX in p.read_text()]
    if left:
        print('fix_cmake_paths: still naming %s: %s' % (WHEEL_PREFIX, left), file=sys.stderr)
        return 1
    print('fix_cmake_paths: %d CMake file(s) rewritten under %s' % (changed, prefix))
    return 0


if __name__ == '__main__':
    sys.exit(main())
