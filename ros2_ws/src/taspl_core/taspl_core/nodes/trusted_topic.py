"""A node's view of who publishes on one of its command topics (PublisherTrust on ROS)."""

from __future__ import annotations

import time
from collections.abc import Sequence

from rclpy.node import Node

from taspl_core.robot.publisher_trust import PublisherTrust

REFRESH_S = 1.0
"""The publisher list is read again when the count changes, and at least this often."""


class TrustedTopic:
    """`refusal()` before acting on a message: '' to act, else why not (logged once per
    change, counted in `refused`)."""

    def __init__(self, node: Node, topic: str, trusted: Sequence[str]) -> None:
        self.node = node
        self.trust = PublisherTrust(node.resolve_topic_name(topic), trusted)
        self.refused = 0
        self._count = -1
        self._read_at = -float("inf")
        self._why = ""

    def refusal(self) -> str:
        if self.trust.anyone:
            return ""
        count = self.node.count_publishers(self.trust.topic)
        if count != self._count or time.monotonic() - self._read_at > REFRESH_S:
            infos = self.node.get_publishers_info_by_topic(self.trust.topic)
            why = self.trust.refusal([(i.node_name, i.node_namespace) for i in infos])
            if why != self._why:
                if why:
                    self.node.get_logger().error(f"holding: {why}")
                else:
                    self.node.get_logger().info(
                        f"{self.trust.topic}: trusted publishers only again"
                    )
            self._count, self._read_at, self._why = count, time.monotonic(), why
        self.refused += bool(self._why)
        return self._why
