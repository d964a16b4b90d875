"""DDS round trip of the TaSPL interfaces: an echo node and a latency probe.

`dds_roundtrip echo` republishes every taspl_msgs message it receives on
`/taspl_roundtrip/<Type>` to `/taspl_roundtrip/<Type>/echo`, unchanged.
`dds_roundtrip ping` sends TaskState messages through it and prints the round
trip latency: the plain-DDS baseline the graph's own latency is compared with,
and the smallest real check that interfaces, typesupport and discovery work.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from taspl_core.nodes import qos
from taspl_core.nodes.node_main import spin_node
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState

MESSAGE_TYPES = (Correction, TaskState, StepCommand, LearnerStatus)
QOS = qos.RELIABLE


def topic_for(msg_type: type) -> str:
    return f"/taspl_roundtrip/{msg_type.__name__}"


class Echo(Node):
    def __init__(self) -> None:
        super().__init__("taspl_roundtrip_echo")
        self._keep = []
        for msg_type in MESSAGE_TYPES:
            pub = self.create_publisher(msg_type, topic_for(msg_type) + "/echo", QOS)
            self._keep.append(
                self.create_subscription(msg_type, topic_for(msg_type), pub.publish, QOS)
            )
        self.get_logger().info(f"echoing {', '.join(t.__name__ for t in MESSAGE_TYPES)}")


class Ping(Node):
    def __init__(self, count: int, rate_hz: float) -> None:
        super().__init__("taspl_roundtrip_ping")
        self.count = count
        self.latencies_us: list[float] = []
        self._sent: dict[int, float] = {}
        self._pub = self.create_publisher(TaskState, topic_for(TaskState), QOS)
        self.create_subscription(TaskState, topic_for(TaskState) + "/echo", self._on_echo, QOS)
        self._next = 0
        self._timer = self.create_timer(1.0 / rate_hz, self._send)

    def ready(self) -> bool:
        return (
            self._pub.get_subscription_count() > 0
            and self.count_publishers(topic_for(TaskState) + "/echo") > 0
        )

    def _send(self) -> None:
        if self._next >= self.count or not self.ready():
            return
        msg = TaskState(s=[0.1, 0.0, -0.02, 0.0], names=["x", "xdot", "theta", "thetadot"])
        msg.observed = [0, 1]
        msg.header.frame_id = str(self._next)
        self._sent[self._next] = time.perf_counter()
        self._next += 1
        self._pub.publish(msg)

    def _on_echo(self, msg: TaskState) -> None:
        sent = self._sent.pop(int(msg.header.frame_id), None)
        if sent is not None:
            self.latencies_us.append((time.perf_counter() - sent) * 1e6)

    def done(self) -> bool:
        return len(self.latencies_us) >= self.count


def main(argv: list[str] | None = None) -> int:
    args_in = rclpy.utilities.remove_ros_args(sys.argv if argv is None else argv)[1:]
    parser = argparse.ArgumentParser(prog="dds_roundtrip", description=__doc__.splitlines()[0])
    parser.add_argument("role", choices=["echo", "ping"])
    parser.add_argument("--count", type=int, default=1000, help="messages to send (ping)")
    parser.add_argument("--rate", type=float, default=200.0, help="messages per second (ping)")
    parser.add_argument("--timeout", type=float, default=60.0, help="seconds before giving up")
    args = parser.parse_args(args_in)

    if args.role == "echo":  # a node like the graph's: SIGINT and SIGTERM stop it cleanly
        ros_args = [a for a in (sys.argv if argv is None else argv) if a not in ("echo",)]
        return spin_node(Echo, "dds_roundtrip", __doc__, ros_args)
    rclpy.init()
    node = Ping(args.count, args.rate)
    try:
        deadline = time.monotonic() + args.timeout
        while not node.done() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        if not node.done():
            print(
                f"dds_roundtrip: {len(node.latencies_us)}/{args.count} echoes in "
                f"{args.timeout:.0f}s; is 'dds_roundtrip echo' running on this ROS_DOMAIN_ID?",
                file=sys.stderr,
            )
            return 1
        lat = np.asarray(node.latencies_us)
        print(
            f"TaskState round trip over DDS ({lat.size} messages): "
            f"p50 {np.percentile(lat, 50):.0f} us, p99 {np.percentile(lat, 99):.0f} us, "
            f"max {lat.max():.0f} us"
        )
        return 0
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
