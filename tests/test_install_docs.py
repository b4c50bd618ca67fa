"""
The README's stock-ROS install names every dependency that the code and the tests import.

On a stock Jazzy install the dependencies come from two places: ``rosdep install`` (the
keys in the packages' ``package.xml``) and the README's ``pip install`` line. Every
third-party module imported anywhere in the packages or the tests must be covered by one
of them. A module missing from :data:`PROVIDERS` fails the test too, so a new dependency
cannot slip in unnoticed.
"""

import re
import sys

from project_paths import ROOT, SRC
from test_architecture import imports_of

#: import name -> ('pip', distribution) or ('rosdep', key)
PROVIDERS = {
    'numpy': ('rosdep', 'python3-numpy'), 'scipy': ('rosdep', 'python3-scipy'),
    'yaml': ('rosdep', 'python3-yaml'), 'matplotlib': ('rosdep', 'python3-matplotlib'),
    'shapely': ('rosdep', 'python3-shapely'), 'pytest': ('rosdep', 'python3-pytest'),
    'setuptools': ('rosdep', 'python3-setuptools'),
    'rclpy': ('rosdep', 'rclpy'), 'rcl_interfaces': ('rosdep', 'rcl_interfaces'),
    'geometry_msgs': ('rosdep', 'geometry_msgs'), 'sensor_msgs': ('rosdep', 'sensor_msgs'),
    'std_msgs': ('rosdep', 'std_msgs'), 'visualization_msgs': ('rosdep', 'visualization_msgs'),
    'ament_flake8': ('rosdep', 'ament_flake8'), 'ament_pep257': ('rosdep', 'ament_pep257'),
    'pybullet': ('pip', 'pybullet'), 'pybullet_utils': ('pip', 'pybullet'),
    'rainflow': ('pip', 'rainflow'), 'gymnasium': ('pip', 'gymnasium'),
    'stable_baselines3': ('pip', 'stable-baselines3'), 'triangle': ('pip', 'triangle'),
    'skfem': ('pip', 'scikit-fem'), 'torch': ('pip', 'torch'),
    'cv2': ('rosdep', 'python3-opencv'), 'pyrealsense2': ('pip', 'pyrealsense2'),
    'rtde_control': ('pip', 'ur-rtde'), 'rtde_receive': ('pip', 'ur-rtde'),
    'dashboard_client': ('pip', 'ur-rtde'), 'std_srvs': ('rosdep', 'std_srvs'),
    'ray': ('pip', 'ray'), 'tqdm': ('pip', 'tqdm'), 'threadpoolctl': ('pip', 'threadpoolctl'),
    'ament_index_python': ('rosdep', 'ament_index_python'),
}
PROJECT = {p.name for p in SRC.iterdir() if (p / 'package.xml').is_file()}
LOCAL = {p.stem for p in (ROOT / 'tests').glob('*.py')}
#: run as modules by the tests (``python -m ament_flake8.main``), not imported
RUN_AS_MODULES = {'ament_flake8', 'ament_pep257'}


def imported_modules():
    files = list((ROOT / 'tests').glob('*.py'))
    files += [p for p in SRC.rglob('*.py') if p.name != 'setup.py']
    found = set(RUN_AS_MODULES)
    for path in files:
        found |= {module for _, module in imports_of(path)}
    return {m for m in found if m not in sys.stdlib_module_names} - PROJECT - LOCAL


def readme_pip_names():
    text = (ROOT / 'README.md').read_text()
    section = text.split('## On a stock ROS 2 Jazzy install', 1)[1].split('\n## ', 1)[0]
    line = re.search(r'pip install (.*?)(?:#|\n\w)', section, re.S).group(1)
    names = set()
    for token in line.replace('\\', ' ').split():
        if not token.startswith('-'):
            names.add(re.split(r'[=<>]', token)[0].lower().replace('_', '-'))
    return names


def rosdep_keys():
    keys = set()
    for xml in SRC.glob('*/package.xml'):
        keys |= set(re.findall(r'<(?:exec_|test_|build_)?depend>([^<]+)</', xml.read_text()))
    return keys


def test_every_imported_dependency_is_installed_by_the_stock_instructions():
    pip, keys = readme_pip_names(), rosdep_keys()
    missing = []
    for module in sorted(imported_modules()):
        if module not in PROVIDERS:
            missing.append('%s: unknown; add it to PROVIDERS and to the install' % module)
            continue
        kind, name = PROVIDERS[module]
        if (kind == 'pip' and name not in pip) or (kind == 'rosdep' and name not in keys):
            missing.append('%s: %s %s is not in the README pip line / package.xml'
                           % (module, kind, name))
    assert not missing, '\n'.join(missing)


def test_the_check_reads_the_readme_line():
    assert {'pybullet', 'rainflow', 'scikit-fem'} <= readme_pip_names()
