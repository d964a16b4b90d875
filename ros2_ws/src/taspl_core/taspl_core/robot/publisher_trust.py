"""Whom a command topic is obeyed from: the publishers a node was configured to trust.

A guard against accidents, not attackers: a second graph or a test script on the same
ROS domain must not move the arm. The check reads the ROS graph (who publishes on the
topic), since the Jazzy rclpy gives a subscription callback no publisher GID
(MessageInfo.publisher_gid came later, ros2/rclpy#1466). So while any publisher the
node does not trust is on the topic, or a trusted name is there twice (a second graph),
every message on it is refused and the arm holds. Against a hostile process on the
network only DDS security (SROS2 enclaves and a governance that lets only the
controller publish joint commands) helps; see docs/safety.md.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence

ANY = "*"


class PublisherTrust:
    """`trusted`: node names ('learner': in any namespace; '/robot/learner': that one
    only), or '*' for anyone."""

    def __init__(self, topic: str, trusted: Sequence[str]) -> None:
        self.topic = topic
        self.trusted = tuple(trusted)
        self.anyone = ANY in self.trusted

    def trusts(self, name: str, namespace: str) -> bool:
        full = f"{namespace.rstrip('/')}/{name}"
        return self.anyone or any(t in (name, full) for t in self.trusted)

    def refusal(self, publishers: Sequence[tuple[str, str]]) -> str:
        """Why messages on the topic are refused now ('' if they are not), from its
        publishers as (node name, namespace)."""
        if self.anyone:
            return ""
        full = [f"{ns.rstrip('/')}/{name}" for name, ns in publishers]
        strangers = sorted(f for f, (n, ns) in zip(full, publishers, strict=True)
                           if not self.trusts(n, ns))  # fmt: skip
        if strangers:
            return (
                f"{self.topic} has publishers this node does not trust ({', '.join(strangers)}; "
                f"trusted: {', '.join(self.trusted)})"
            )
        twice = sorted(f for f, count in Counter(full).items() if count > 1)
        if twice:
            return f"{self.topic} has {', '.join(twice)} twice: a second graph on this domain?"
        return ""
