"""Every topic of the graph as raw CDR, followed as topics appear: what the recorder and the
viewer bridge both take. Each topic is subscribed with the QoS its publishers offer
(reliable only when all of them are, transient-local likewise); messages are never
deserialized on the way."""

from __future__ import annotations

import importlib
import re
from collections.abc import Callable
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.subscription import Subscription

CUSTOM_MESSAGE_PACKAGES = ("taspl_msgs",)
"""Packages whose .msg files the type store reads from their share folders (the ROS 2 Jazzy
types are rosbags' own)."""


def custom_shares(node: Node) -> list[Path]:
    """The share folders of CUSTOM_MESSAGE_PACKAGES that are installed (a warning each not)."""
    shares = []
    for pkg in CUSTOM_MESSAGE_PACKAGES:
        try:
            shares.append(Path(get_package_share_directory(pkg)))
        except PackageNotFoundError:
            node.get_logger().warning(f"{pkg} is not installed; its topics cannot be followed")
    return shares


def subscription_qos(offered: list[QoSProfile], depth: int) -> QoSProfile:
    """The QoS that matches every offering publisher without losing what they keep."""
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE for p in offered)
    latched = bool(offered) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in offered
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def message_class(type_name: str) -> type:
    package, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


Opener = Callable[[str, str, list[QoSProfile]], Callable[[bytes], None] | None]
"""(topic, type name, offered QoS) -> what to do with each message's CDR bytes, or None to
follow it later (`follow`)."""


class TopicFollower:
    """Looks for new topics every `period` s (wall time: sim time stops while lockstep
    waits); each that has a publisher, a type `knows` accepts and a name `exclude` does
    not match is told to `open_topic`, and followed at once if that gives a callback."""

    def __init__(
        self,
        node: Node,
        knows: Callable[[str], bool],
        open_topic: Opener,
        *,
        period: float,
        depth: int,
        exclude: str = "",
    ) -> None:
        self.node, self._knows, self._open = node, knows, open_topic
        self.depth = depth
        try:
            self._exclude = re.compile(exclude) if exclude else None
        except re.error as exc:
            raise ValueError(f"exclude {exclude!r} is not a regular expression: {exc}") from None
        self.found: dict[str, tuple[str, list[QoSProfile]]] = {}
        """Each topic told to open_topic: its type and the QoS its publishers offered."""
        self.followed: dict[str, Subscription] = {}
        self._skipped: set[str] = set()
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(period, self.discover, clock=wall)
        self.discover()

    def discover(self) -> None:
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.found or topic in self._skipped:
                continue
            if self._exclude and self._exclude.search(topic):
                self._skipped.add(topic)
                continue
            if len(types) != 1 or not self._knows(types[0]):
                self.node.get_logger().warning(f"not following {topic}: type {types} is unknown")
                self._skipped.add(topic)
                continue
            offered = [info.qos_profile for info in self.node.get_publishers_info_by_topic(topic)]
            if not offered:
                continue  # only subscribers so far; look again when a publisher appears
            self.found[topic] = (types[0], offered)
            if (callback := self._open(topic, types[0], offered)) is not None:
                self.follow(topic, callback)

    def follow(self, topic: str, callback: Callable[[bytes], None]) -> None:
        type_name, offered = self.found[topic]
        self.followed[topic] = self.node.create_subscription(
            message_class(type_name),
            topic,
            callback,
            subscription_qos(offered, self.depth),
            raw=True,
        )

    def unfollow(self, topic: str) -> None:
        self.node.destroy_subscription(self.followed.pop(topic))
