#!/bin/bash
# Source ROS 2 Jazzy and the Chaski workspace, then run the command (ros2 run chaski_ros agent ...).
set -e
source /opt/ros/jazzy/setup.bash
source /ws/install/setup.bash
exec "$@"
