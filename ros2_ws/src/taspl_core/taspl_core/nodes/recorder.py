"""recorder: every topic of the graph, as raw CDR, into one rosbag2 MCAP bag.

Topics are followed as they appear (topic_follower, shared with viewer_bridge), each
with the QoS its publishers offer, and that QoS goes into the bag, as `ros2 bag record`
does. Messages are never deserialized on the way.
"""

from __future__ import annotations

import sys
from datetime import datetime
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from taspl_core.bags.bag_io import BagFull, BagWriter, RecorderSettings, make_typestore
from taspl_core.method.settings import from_flat
from taspl_core.nodes.node_main import declare_settings, spin_node
from taspl_core.nodes.topic_follower import TopicFollower, custom_shares


def _qos_time(duration) -> QosTime:
    sec, nsec = divmod(duration.nanoseconds, 1_000_000_000)
    return QosTime(int(sec), int(nsec))


def to_bag_qos(profile: QoSProfile) -> Qos:
    """rclpy's QoS as rosbags stores it; the enums share rmw's numbering."""
    return Qos(
        QosHistory(int(profile.history)),
        profile.depth,
        QosReliability(int(profile.reliability)),
        QosDurability(int(profile.durability)),
        _qos_time(profile.deadline),
        _qos_time(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        _qos_time(profile.liveliness_lease_duration),
        profile.avoid_ros_namespace_conventions,
    )


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        cfg = from_flat(RecorderSettings(), declare_settings(self, RecorderSettings()))
        self.warn_free_mb = cfg.warn_free_mb
        path = Path(cfg.output or f"bags/taspl_{datetime.now():%Y%m%d_%H%M%S}")
        try:
            self.bag = BagWriter(
                path,
                make_typestore(custom_shares(self)),
                round(cfg.max_bag_size_mb * 1e6),
                round(cfg.min_free_mb * 1e6),
            )
        except (OSError, FileExistsError) as exc:
            self.get_logger().error(f"cannot record: {exc}")
            raise SystemExit(1) from None
        self._warned_free = False
        self._full: str = ""
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # sim time stops while lockstep waits
        self.create_timer(cfg.flush_period, self._flush, clock=wall)
        self.topics = TopicFollower(
            self,
            self.bag.knows,
            self._record,
            period=cfg.discovery_period,
            depth=cfg.queue_depth,
            exclude=cfg.exclude,
        )
        self.get_logger().info(f"recording to {path}")

    def _record(self, topic: str, type_name: str, offered: list[QoSProfile]):
        self.bag.add_topic(topic, type_name, [to_bag_qos(p) for p in offered])
        self.get_logger().info(f"recording {topic} [{type_name}]")

        def write(data: bytes) -> None:
            try:
                self.bag.write(topic, self.get_clock().now().nanoseconds, data)
            except OSError as exc:  # BagFull, or the disk filled by someone else
                self._stop(exc)

        return write

    def _flush(self) -> None:
        try:
            self.bag.flush()
            self.bag.check_room()
        except OSError as exc:
            self._stop(exc)
        free_mb = self.bag.free_bytes() / 1e6
        if free_mb < self.warn_free_mb and not self._warned_free:
            self._warned_free = True
            self.get_logger().warning(
                f"{free_mb:.0f} MB free under {self.bag.path}: recording stops (and the graph "
                f"with it) when too little is left to close the bag"
            )

    def _stop(self, exc: OSError) -> None:
        """The bag cannot take more: close it whole and end, non-zero (bringup stops the
        graph, so nothing runs unrecorded)."""
        self._full = (
            f"recording stopped: {exc}"
            if isinstance(exc, BagFull)
            else (f"recording stopped: writing {self.bag.path} failed ({exc.strerror or exc})")
        )
        raise SystemExit(1)

    def close(self) -> None:
        if self._full:
            self.get_logger().error(self._full)
        try:
            self.bag.close()
        except OSError as exc:
            self.get_logger().error(
                f"could not close {self.bag.path} ({exc.strerror or exc}); "
                f"bag_info --recover {self.bag.path} OUT saves what it holds"
            )
            return
        total = sum(self.bag.counts.values())
        self.get_logger().info(
            f"closed {self.bag.path}: {total} messages on {len(self.bag.counts)} topics"
        )


def main(argv: list[str] | None = None) -> int:
    return spin_node(Recorder, "recorder", __doc__, argv, (RecorderSettings(),))


if __name__ == "__main__":
    sys.exit(main())
