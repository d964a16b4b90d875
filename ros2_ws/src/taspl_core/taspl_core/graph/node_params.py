"""A node's parameters as its package's YAML files give them, outside a running graph.

Retraining, the offline teaching script and the robot tasks of `bench` must
learn with the settings the learner would get, and those live once, in
config/<node>.yaml and config/<node>_<task>.yaml of the installed package.
This merges them in the order bringup and the launch files load them. It needs
the ament index (the workspace built and sourced), not rclpy or DDS.
"""

from __future__ import annotations

from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory


def node_parameters(package: str, node: str, task: str | None = None) -> dict:
    """config/<node>.yaml, then config/<node>_<task>.yaml on top, of `package`."""
    config = Path(get_package_share_directory(package)) / "config"
    names = [f"{node}.yaml"] + ([f"{node}_{task}.yaml"] if task else [])
    params: dict = {}
    for name in names:
        path = config / name
        if path.exists():
            params |= yaml.safe_load(path.read_text())[node]["ros__parameters"]
    return params


def learner_parameters(task: str) -> dict:
    """The learner's parameters for `task`."""
    return node_parameters("taspl_core", "learner", task)
