# A stock ROS 2 Jazzy deployment of the project: apt's ROS packages, the Python
# dependencies from PyPI at the project's pinned versions, and the colcon-built workspace.
# Build from the repository root:  docker build -f docker/Dockerfile -t lifespan .
# This image has not been built on the project's development machines (no Docker engine
# there); see docker/README.md.
FROM ros:jazzy

ENV DEBIAN_FRONTEND=noninteractive
SHELL ["/bin/bash", "-c"]

# ROS 2 Jazzy packages: the same names the PyPI-wheel environment installs
# (env/requirements.in), here from the ROS apt repository.
RUN apt-get update && apt-get install -y --no-install-recommends \
    python3-pip python3-venv libusb-1.0-0 \
    ros-jazzy-ament-cmake \
    ros-jazzy-ament-cmake-core \
    ros-jazzy-ament-cmake-cppcheck \
    ros-jazzy-ament-cmake-cpplint \
    ros-jazzy-ament-cmake-export-definitions \
    ros-jazzy-ament-cmake-export-dependencies \
    ros-jazzy-ament-cmake-export-include-directories \
    ros-jazzy-ament-cmake-export-interfaces \
    ros-jazzy-ament-cmake-export-libraries \
    ros-jazzy-ament-cmake-export-link-flags \
    ros-jazzy-ament-cmake-export-targets \
    ros-jazzy-ament-cmake-flake8 \
    ros-jazzy-ament-cmake-gen-version-h \
    ros-jazzy-ament-cmake-gmock \
    ros-jazzy-ament-cmake-gtest \
    ros-jazzy-ament-cmake-include-directories \
    ros-jazzy-ament-cmake-libraries \
    ros-jazzy-ament-cmake-pep257 \
    ros-jazzy-ament-cmake-pytest \
    ros-jazzy-ament-cmake-python \
    ros-jazzy-ament-cmake-ros \
    ros-jazzy-ament-cmake-target-dependencies \
    ros-jazzy-ament-cmake-test \
    ros-jazzy-ament-cmake-uncrustify \
    ros-jazzy-ament-cmake-vendor-package \
    ros-jazzy-ament-cmake-version \
    ros-jazzy-ament-cppcheck \
    ros-jazzy-ament-cpplint \
    ros-jazzy-ament-flake8 \
    ros-jazzy-ament-index-cpp \
    ros-jazzy-ament-index-python \
    ros-jazzy-ament-lint \
    ros-jazzy-ament-package \
    ros-jazzy-ament-pep257 \
    ros-jazzy-ament-uncrustify \
    ros-jazzy-common-interfaces \
    ros-jazzy-domain-coordinator \
    ros-jazzy-fastrtps-cmake-module \
    ros-jazzy-gmock-vendor \
    ros-jazzy-gtest-vendor \
    ros-jazzy-pybind11-vendor \
    ros-jazzy-python-cmake-module \
    ros-jazzy-rclpy \
    ros-jazzy-rmw-fastrtps-cpp \
    ros-jazzy-rmw-implementation-cmake \
    ros-jazzy-rosidl-adapter \
    ros-jazzy-rosidl-cli \
    ros-jazzy-rosidl-cmake \
    ros-jazzy-rosidl-core-generators \
    ros-jazzy-rosidl-core-runtime \
    ros-jazzy-rosidl-default-generators \
    ros-jazzy-rosidl-default-runtime \
    ros-jazzy-rosidl-dynamic-typesupport \
    ros-jazzy-rosidl-dynamic-typesupport-fastrtps \
    ros-jazzy-rosidl-generator-c \
    ros-jazzy-rosidl-generator-cpp \
    ros-jazzy-rosidl-generator-py \
    ros-jazzy-rosidl-generator-type-description \
    ros-jazzy-rosidl-parser \
    ros-jazzy-rosidl-pycommon \
    ros-jazzy-rosidl-runtime-c \
    ros-jazzy-rosidl-runtime-cpp \
    ros-jazzy-rosidl-typesupport-c \
    ros-jazzy-rosidl-typesupport-cpp \
    ros-jazzy-rosidl-typesupport-fastrtps-c \
    ros-jazzy-rosidl-typesupport-fastrtps-cpp \
    ros-jazzy-rosidl-typesupport-interface \
    ros-jazzy-rosidl-typesupport-introspection-c \
    ros-jazzy-rosidl-typesupport-introspection-cpp \
    ros-jazzy-rpyutils \
    && rm -rf /var/lib/apt/lists/*

# Python dependencies (not ROS) at the versions of env/constraints.txt, in a venv that can
# see apt's ROS Python packages. torch: pass the PyTorch CPU wheel index as TORCH_INDEX to
# avoid the multi-GB CUDA build that plain PyPI serves.
ARG TORCH_INDEX=
COPY env/constraints.txt /opt/lifespan/constraints.txt
RUN python3 -m venv --system-site-packages /opt/lifespan/venv \
    && grep -v '^ros-\|^rclpy\|^rosidl\|_msgs==\|^colcon\|^catkin\|^builtin_interfaces\|^rcl\|^rmw\|^service_msgs\|^type_description\|^unique_identifier\|^ament\|^rpyutils\|^lark\|^empy' \
        /opt/lifespan/constraints.txt > /opt/lifespan/py-constraints.txt \
    && /opt/lifespan/venv/bin/pip install ${TORCH_INDEX:+--extra-index-url $TORCH_INDEX} \
        -c /opt/lifespan/py-constraints.txt \
        colcon-common-extensions \
        pybullet \
        torch \
        numpy \
        scipy \
        threadpoolctl \
        opencv-python-headless \
        rainflow \
        PyYAML \
        matplotlib \
        pillow \
        gymnasium \
        stable-baselines3 \
        tensorboard \
        tqdm \
        rich \
        ur-rtde \
        pyrealsense2 \
        ray \
        triangle \
        shapely \
        scikit-fem \
        pytest \
        pytest-timeout \
        flake8 \
        flake8-builtins \
        flake8-comprehensions \
        flake8-docstrings \
        flake8-import-order \
        flake8-quotes \
        pydocstyle \
        mypy \
        types-PyYAML

# The workspace, built against the apt ROS underlay.
COPY ros_ws/src /opt/lifespan/ros_ws/src
WORKDIR /opt/lifespan/ros_ws
RUN source /opt/ros/jazzy/setup.bash && source /opt/lifespan/venv/bin/activate \
    && colcon build --cmake-args -DBUILD_TESTING=OFF

COPY docker/entrypoint.sh /opt/lifespan/entrypoint.sh
ENTRYPOINT ["/opt/lifespan/entrypoint.sh"]
CMD ["ros2", "run", "lifespan_fea", "fea_node"]
