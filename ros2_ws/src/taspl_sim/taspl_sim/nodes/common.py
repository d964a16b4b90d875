"""What the taspl_sim nodes share: defaults from config/<node>.yaml, QoS, stamps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

LOCKSTEP_QOS = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""Every sample of a lockstep loop arrives, late joiners included (nothing moves until then)."""

COMMAND_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
"""Reliable and volatile: matches reliable publishers of either durability (the controller's)."""

SENSOR_QOS = qos_profile_sensor_data


def defaults(name: str) -> dict[str, Any]:
    """config/<name>.yaml's parameters: the one place the defaults live."""
    path = Path(get_package_share_directory("taspl_sim")) / "config" / f"{name}.yaml"
    with path.open() as f:
        return yaml.safe_load(f)[name]["ros__parameters"]


def declare(node: Node, name: str, descriptions: dict[str, str]) -> dict[str, Any]:
    """Declare every parameter with its YAML default and description; return their values."""
    d = defaults(name)
    return {
        key: node.declare_parameter(key, d[key], ParameterDescriptor(description=text)).value
        for key, text in descriptions.items()
    }


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec
