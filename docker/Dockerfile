# Chaski on ROS 2 Jazzy: the packages built with colcon in a workspace, as a ROS 2 user builds them.
#   docker build -f docker/Dockerfile -t chaski .
#   docker run --rm -it chaski ros2 run chaski_ros agent --name left --plan /ws/src/chaski/plans/barrett_two_arm.yaml
#   docker compose -f docker/compose.yaml up      # the simulator and two agents on one DDS domain
FROM ros:jazzy
SHELL ["/bin/bash", "-o", "pipefail", "-c"]

# chaski_core's Python dependencies from Ubuntu 24.04; the ROS message packages the nodes use
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-yaml python3-tqdm python3-matplotlib python3-pil \
        ros-jazzy-rosgraph-msgs ros-jazzy-sensor-msgs ros-jazzy-std-msgs ros-jazzy-lifecycle-msgs \
        ros-jazzy-action-msgs \
    && rm -rf /var/lib/apt/lists/*
# PyBullet has no Debian/ROS package, nor numba (the dispatcher's compiled distance kernel; without
# it the same numpy code runs, slower): from PyPI, pinned as in requirements-sim.txt and requirements.txt
COPY requirements-sim.txt /tmp/requirements-sim.txt
COPY requirements.txt /tmp/requirements.txt
RUN pip3 install --no-cache-dir --break-system-packages "$(grep -E '^pybullet==' /tmp/requirements-sim.txt)" \
        "$(grep -E '^numba==' /tmp/requirements.txt)"

WORKDIR /ws/src/chaski
COPY chaski_core chaski_core
COPY chaski_msgs_py chaski_msgs_py
COPY chaski_ros chaski_ros
COPY chaski_sim chaski_sim
COPY plans plans
WORKDIR /ws
RUN source /opt/ros/jazzy/setup.bash \
    && colcon build --packages-select chaski_core chaski_msgs_py chaski_ros chaski_sim \
    && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
