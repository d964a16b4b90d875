"""What the taspl_sim nodes share: defaults from config/<node>.yaml and QoS (taspl_core's),
stamps."""

from __future__ import annotations

from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node

from taspl_core.graph.node_params import node_parameters
from taspl_core.nodes import qos
from taspl_core.nodes.node_main import declare_yaml_parameters

LOCKSTEP_QOS = qos.LOCKSTEP
COMMAND_QOS = qos.RELIABLE
SENSOR_QOS = qos.SENSOR


def defaults(name: str) -> dict[str, Any]:
    """config/<name>.yaml's parameters: the one place the defaults live."""
    return node_parameters("taspl_sim", name)


def declare(node: Node, name: str, descriptions: dict[str, str]) -> dict[str, Any]:
    """Declare every parameter with its YAML default and description; return their values."""
    return declare_yaml_parameters(node, "taspl_sim", name, descriptions)


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec
