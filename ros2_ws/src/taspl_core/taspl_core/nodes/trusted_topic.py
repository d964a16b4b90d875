"""A node's view of who publishes on one of its command topics (PublisherTrust on ROS)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from taspl_core.robot.publisher_trust import PublisherTrust, Verdict

REFRESH_S = 1.0
"""The publisher list is read again when the count changes, and at least this often."""
RETRY_S = 0.02
"""A message held for a publisher's unknown name is judged again this often..."""
NAME_WAIT_S = 3.0
"""...for this long; a name still unknown then counts as untrusted."""


class TrustedTopic:
    """`offer(msg)` instead of acting on a message: `act(msg)` runs now if the topic's
    publishers are all trusted, later if a name is still unknown (the newest message
    held), never if a stranger publishes (counted in `refused`; one log line per change)."""

    def __init__(
        self,
        node: Node,
        topic: str,
        trusted: Sequence[str],
        act: Callable[[Any], None],
        refuse: Callable[[str], None] | None = None,
    ) -> None:
        """`refuse(why)`, if given, hears each refused message."""
        self.node = node
        self.act = act
        self.refuse = refuse
        self.trust = PublisherTrust(node.resolve_topic_name(topic), trusted)
        self.refused = 0
        self._count = -1
        self._read_at = -float("inf")
        self._verdict, self._why = Verdict.OBEY, ""
        self._held: Any = None
        self._held_since, self._held_count = 0.0, 0
        self._retry = node.create_timer(
            RETRY_S, self._judge_held, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self._retry.cancel()

    def offer(self, msg: Any) -> None:
        verdict = self._verdict_now()
        if verdict is Verdict.OBEY:
            self._drop_held()  # a newer message is acted on: the held one is stale
            self.act(msg)
        elif verdict is Verdict.WAIT:
            if self._held is None:  # the timer runs from the first held message
                self._held_since, self._held_count = time.monotonic(), self._count
                self._retry.reset()
            self._held = msg
        else:
            self._drop_held()
            self._refuse(self._why)

    def _drop_held(self) -> None:
        if self._held is not None:
            self._held = None
            self._retry.cancel()
            self._refuse("a newer message came before its publisher was known")

    def _refuse(self, why: str) -> None:
        self.refused += 1
        if self.refuse is not None:
            self.refuse(why)

    def _judge_held(self) -> None:
        verdict = self._verdict_now(force=True)
        if verdict is Verdict.WAIT and time.monotonic() - self._held_since < NAME_WAIT_S:
            return
        self._retry.cancel()
        held, self._held = self._held, None
        if held is None:
            return
        if verdict is Verdict.OBEY and self._count >= self._held_count:
            self.act(held)  # no publisher left meanwhile: the held message was a trusted one's
        else:
            self._refuse(self._why or "its publisher left before it was known")
            if verdict is Verdict.WAIT:
                self.node.get_logger().error(
                    f"holding: {self._why} after {NAME_WAIT_S:g} s; refused as untrusted"
                )

    def _verdict_now(self, force: bool = False) -> Verdict:
        if self.trust.anyone:
            return Verdict.OBEY
        count = self.node.count_publishers(self.trust.topic)
        if force or count != self._count or time.monotonic() - self._read_at > REFRESH_S:
            infos = self.node.get_publishers_info_by_topic(self.trust.topic)
            verdict, why = self.trust.judge([(i.node_name, i.node_namespace) for i in infos])
            if why != self._why and verdict is not Verdict.WAIT:
                if verdict is Verdict.REFUSE:
                    self.node.get_logger().error(f"holding: {why}")
                elif self._verdict is Verdict.REFUSE:
                    self.node.get_logger().info(
                        f"{self.trust.topic}: trusted publishers only again"
                    )
            self._count, self._read_at = count, time.monotonic()
            self._verdict, self._why = verdict, why
        return self._verdict
