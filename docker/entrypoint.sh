#!/usr/bin/env bash
# Source the ROS underlay, the Python venv and the project's workspace, then run the command.
set -e
source /opt/ros/jazzy/setup.bash
source /opt/lifespan/venv/bin/activate
source /opt/lifespan/ros_ws/install/setup.bash
exec "$@"
