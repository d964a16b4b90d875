"""viewer_bridge: every topic of the graph, live, to Foxglove (the pip world's foxglove_bridge).

Topics are followed as they appear (topic_follower, as the recorder does) and each is
advertised as a Foxglove channel with its full ros2msg definition; a topic is taken off DDS,
as raw CDR, only while a viewer subscribes to it (graph.foxglove_relay). Serves on
127.0.0.1:8765 by default; open it in Foxglove with "Open connection" > "Foxglove WebSocket"
and the layout share/taspl_core/foxglove/taspl_layout.json.
"""

from __future__ import annotations

import sys

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile

from taspl_core.bags.bag_io import make_typestore
from taspl_core.graph.foxglove_relay import FoxgloveRelay, ViewerBridgeSettings
from taspl_core.method.settings import from_flat
from taspl_core.nodes.node_main import declare_settings, spin_node
from taspl_core.nodes.topic_follower import TopicFollower, custom_shares

RECONCILE_PERIOD_S = 0.1
"""How soon a viewer's new subscription starts taking its topic off DDS."""


class ViewerBridge(Node):
    def __init__(self) -> None:
        super().__init__("viewer_bridge")
        cfg = from_flat(ViewerBridgeSettings(), declare_settings(self, ViewerBridgeSettings()))
        self.relay = FoxgloveRelay(make_typestore(custom_shares(self)), cfg)
        self.topics = TopicFollower(
            self,
            self.relay.knows,
            self._advertise,
            period=cfg.discovery_period,
            depth=cfg.queue_depth,
            exclude=cfg.exclude,
        )
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # sim time stops while lockstep waits
        self.create_timer(RECONCILE_PERIOD_S, self._reconcile, clock=wall)
        self.get_logger().info(
            f"serving the graph to Foxglove at {self.relay.url} "
            "(Open connection > Foxglove WebSocket)"
        )

    def _advertise(self, topic: str, type_name: str, offered: list[QoSProfile]) -> None:
        self.relay.advertise(topic, type_name)
        self.get_logger().info(f"advertising {topic} [{type_name}]")

    def _reconcile(self) -> None:
        """Take off DDS exactly the topics some viewer subscribes to."""
        wanted = self.relay.wanted()
        for topic in wanted - self.topics.followed.keys():
            self.topics.follow(topic, lambda cdr, topic=topic: self._relay(topic, cdr))
            self.get_logger().info(f"streaming {topic}: a viewer subscribed")
        for topic in self.topics.followed.keys() - wanted:
            self.topics.unfollow(topic)
            self.get_logger().info(f"not streaming {topic}: no viewer subscribes")

    def _relay(self, topic: str, cdr: bytes) -> None:
        self.relay.send(topic, cdr, self.get_clock().now().nanoseconds)

    def close(self) -> None:
        self.relay.close()


def main(argv: list[str] | None = None) -> int:
    return spin_node(ViewerBridge, "viewer_bridge", __doc__, argv, (ViewerBridgeSettings(),))


if __name__ == "__main__":
    sys.exit(main())
