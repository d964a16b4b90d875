"""Whom a command topic is obeyed from: the publishers a node was configured to trust.

A guard against accidents, not attackers: a second graph or a test script on the same
ROS domain must not move the arm. The check reads the ROS graph (who publishes on the
topic), since the Jazzy rclpy gives a subscription callback no publisher GID
(MessageInfo.publisher_gid came later, ros2/rclpy#1466). So while any publisher the
node does not trust is on the topic, or a trusted name is there twice (a second graph),
every message on it is refused and the arm holds. A message that comes before its
publisher is in the graph, or before DDS has reported the publisher's node name, is
held (the trusted peer's first message often arrives first) and obeyed only if the
publishers, unchanged, turn out all trusted. Against a hostile process on the
network only DDS security helps (SROS2 enclaves); see docs/safety.md.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from enum import Enum

ANY = "*"
UNKNOWN_NAME = "_NODE_NAME_UNKNOWN_"
"""What the ROS graph calls a publisher whose node's name has not been discovered yet."""


class Verdict(Enum):
    OBEY = "obey"
    WAIT = "wait"  # a publisher's name is not known yet
    REFUSE = "refuse"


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

    def judge(self, publishers: Sequence[tuple[str, str]]) -> tuple[Verdict, str]:
        """Whether messages on the topic are obeyed now, and why not, from its publishers
        as (node name, namespace)."""
        if self.anyone:
            return Verdict.OBEY, ""
        known = [(n, ns) for n, ns in publishers if n != UNKNOWN_NAME]
        full = [f"{ns.rstrip('/')}/{n}" for n, ns in known]
        strangers = sorted(
            f for f, (n, ns) in zip(full, known, strict=True) if not self.trusts(n, ns)
        )
        if strangers:
            return Verdict.REFUSE, (
                f"{self.topic} has publishers this node does not trust ({', '.join(strangers)}; "
                f"trusted: {', '.join(self.trusted)})"
            )
        if twice := sorted(f for f, count in Counter(full).items() if count > 1):
            return Verdict.REFUSE, (
                f"{self.topic} has {', '.join(twice)} twice: a second graph on this domain?"
            )
        if not publishers or len(known) < len(publishers):
            return Verdict.WAIT, f"{self.topic}: a publisher's node name is not known yet"
        return Verdict.OBEY, ""
