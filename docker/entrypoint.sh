#!/usr/bin/env bash
# Runs the container's command in the project's environment: env.sh for the
# pip set-up, /opt/ros/jazzy plus the workspace overlay on a system ROS 2.
set -e
if [ -f /opt/ros/jazzy/setup.bash ]; then
  . /opt/ros/jazzy/setup.bash
  . /taspl/ros2_ws/install/setup.bash
else
  . /taspl/env.sh
fi
exec "$@"
