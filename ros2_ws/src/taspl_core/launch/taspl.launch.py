"""ros2 launch taspl_core taspl.launch.py task:=car_balance teacher:=oracle mode:=teach

The same graph as the `bringup` command, from the same description
(taspl_core.graph.description): every GraphOptions field is a launch argument, and
when any node ends the whole launch shuts down, as bringup stops its graph. The
keyboard teacher needs a terminal of its own, so it is not launched here:
run `ros2 run taspl_teleop keyboard` in another terminal.
"""

import os
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    SetEnvironmentVariable,
    Shutdown,
)
from launch.event_handlers import OnProcessExit
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from taspl_core.graph.description import DISCOVERY, GraphOptions, describe_graph, discovery_range
from taspl_core.robot.task_registry import make_task


def _nodes(context):
    values = {name: LaunchConfiguration(name).perform(context) for name in GraphOptions.names()}
    opts = GraphOptions.from_strings(values)
    environ = dict(os.environ)
    actions = [SetEnvironmentVariable(DISCOVERY, discovery_range(opts, environ))]
    share = lambda pkg: Path(get_package_share_directory(pkg))  # noqa: E731
    for spec in describe_graph(opts, share, make_task(opts.task).control_rate):
        if spec.interactive:
            actions.append(
                LogInfo(msg=f"run `ros2 run {spec.package} {spec.executable}` in its own terminal")
            )
            continue
        node = Node(
            package=spec.package,
            executable=spec.executable,
            name=spec.name,
            arguments=list(spec.arguments),
            parameters=[
                *(str(f) for f in spec.param_files),
                spec.parameters,
                *(str(f) for f in spec.user_files),
                spec.overrides,
            ],
            output="screen",
        )
        # As bringup does: when any node ends (the learner's episodes done, or a crash),
        # the whole graph shuts down; `ros2 launch` exits non-zero if one failed.
        stop = OnProcessExit(target_action=node, on_exit=[Shutdown(reason=f"{spec.name} ended")])
        actions += [node, RegisterEventHandler(stop)]
    return actions


def generate_launch_description():
    arguments = [
        DeclareLaunchArgument(name, default_value=value)
        for name, value in GraphOptions().as_strings().items()
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_nodes)])
