"""What the three teacher nodes share: topics, QoS, parameter defaults and a status topic."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.timer import Timer

from taspl_core.nodes import qos
from taspl_core.nodes.node_main import declare_yaml_parameters
from taspl_msgs.msg import Correction

STATE_TOPIC = "/taspl/state"
CORRECTION_TOPIC = "/taspl/correction"
STATUS_TOPIC = "/diagnostics"

RELIABLE = qos.RELIABLE
"""The human teachers' corrections: reliable."""
LATCHED = qos.LOCKSTEP
"""The oracle in lockstep, as the sim and tracker send: every sample, late joiners included
(the first state of an episode may go out before the oracle is up)."""
SENSOR = qos.SENSOR
"""Streams where only the newest sample matters (state for a human teacher, joy)."""


def declare_parameters(
    node: Node, package: str, name: str, descriptions: dict[str, str]
) -> dict[str, Any]:
    """Declare every parameter in `descriptions` with its YAML default; return their values."""
    return declare_yaml_parameters(node, package, name, descriptions)


def wall_timer(node: Node, period_s: float, callback: Callable[[], None]) -> Timer:
    """A timer on the steady clock: input polling and status go on while a lockstep
    simulator's /clock (the node clock under use_sim_time) stands still."""
    return node.create_timer(period_s, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


class Status:
    """Counters and flags of one node, published as a DiagnosticArray on /diagnostics.

    One DiagnosticStatus named after the node; every counter or flag is a
    key/value pair. `level` goes to WARN while any `warn_if` flag is true.
    """

    def __init__(self, node: Node, period_s: float, warn_if: Sequence[str] = ()) -> None:
        self._node = node
        self._warn_if = tuple(warn_if)
        self.values: dict[str, Any] = {}
        self.message = "ok"
        self._pub = node.create_publisher(DiagnosticArray, STATUS_TOPIC, 10)
        wall_timer(node, period_s, self.publish)

    def count(self, key: str, n: int = 1) -> None:
        self.values[key] = self.values.get(key, 0) + n

    def set(self, key: str, value: Any) -> None:
        self.values[key] = value

    def publish(self) -> None:
        warn = any(self.values.get(k) for k in self._warn_if)
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
            name=self._node.get_name(),
            message=self.message,
            hardware_id="",
            values=[KeyValue(key=k, value=_text(v)) for k, v in sorted(self.values.items())],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._pub.publish(msg)


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    return str(value)


def correction(h: Sequence[int], stamp: Any, frame_id: str, source: str) -> Correction:
    """A Correction for the state stamped `stamp` (header.stamp is the state's, by contract)."""
    msg = Correction(h=[int(v) for v in h], source=source)
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    return msg
