"""docker/Dockerfile installs every package the environment step installs."""

from project_paths import ROOT


def required_names():
    lines = (ROOT / 'env' / 'requirements.in').read_text().splitlines()
    return [line.split('#')[0].strip() for line in lines if line.split('#')[0].strip()]


def test_dockerfile_names_every_required_package():
    dockerfile = (ROOT / 'docker' / 'Dockerfile').read_text()
    words = set(dockerfile.replace('\\', ' ').split())
    missing = [name for name in required_names() if name not in words]
    assert not missing, 'docker/Dockerfile does not install: %s' % missing


def test_dockerfile_is_on_ros_jazzy_and_builds_the_workspace():
    dockerfile = (ROOT / 'docker' / 'Dockerfile').read_text()
    assert 'FROM ros:jazzy' in dockerfile
    assert 'colcon build' in dockerfile
    assert (ROOT / 'docker' / 'entrypoint.sh').is_file()


def test_requirements_are_all_pinned_in_the_lock():
    pins = {}
    for line in (ROOT / 'env' / 'constraints.txt').read_text().splitlines():
        if '==' in line and not line.startswith('#'):
            name, version = line.split('==', 1)
            pins[name.lower().replace('_', '-')] = version
    unpinned = [n for n in required_names() if n.lower().replace('_', '-') not in pins]
    assert not unpinned, 'not pinned in env/constraints.txt: %s' % unpinned
