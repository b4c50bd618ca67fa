#!/usr/bin/env bash
# Run a command inside the project's environment: the virtual environment plus the sourced
# colcon workspace (ros_ws/install/setup.bash). Example: env/run.sh python -m pytest tests
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=${LIFESPAN_VENV:-$ROOT/.venv}
if [ ! -x "$VENV/bin/python" ] || [ ! -f "$ROOT/ros_ws/install/setup.bash" ]; then
    echo "run.sh: no environment yet; run 'make setup' first" >&2
    exit 1
fi
# shellcheck disable=SC1091
source "$VENV/bin/activate"
export CMAKE_PREFIX_PATH=$VENV AMENT_PREFIX_PATH=$VENV
set +u
# shellcheck disable=SC1091
source "$ROOT/ros_ws/install/setup.bash"
# DDS discovery on this host (the environment file ros2 run users source; it is read from
# the source tree, so it holds before the first build too)
# shellcheck disable=SC1091
source "$ROOT/ros_ws/src/lifespan_tools/environment/host_discovery.sh"
exec "$@"
