"""recorder: every topic of the graph, as raw CDR, into one rosbag2 MCAP bag.

Topics are discovered continuously, so ones that appear later are recorded
too. Each is subscribed with the QoS its publishers offer (reliable only when
all of them are, transient-local likewise) and that QoS goes into the bag, as
`ros2 bag record` does. Messages are never deserialized on the way.
"""

from __future__ import annotations

import importlib
import re
import sys
from datetime import datetime
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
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

CUSTOM_MESSAGE_PACKAGES = ("taspl_msgs",)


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


class Recorder(Node):
    def __init__(self) -> None:
        super().__init__("recorder")
        cfg = from_flat(RecorderSettings(), declare_settings(self, RecorderSettings()))
        self.discovery_period, self.depth = cfg.discovery_period, cfg.queue_depth
        self.warn_free_mb = cfg.warn_free_mb
        self._exclude = re.compile(cfg.exclude) if cfg.exclude else None
        output, flush_period = cfg.output, cfg.flush_period
        max_mb, min_free_mb = cfg.max_bag_size_mb, cfg.min_free_mb

        path = Path(output or f"bags/taspl_{datetime.now():%Y%m%d_%H%M%S}")
        try:
            self.bag = BagWriter(
                path,
                make_typestore(self._custom_shares()),
                round(max_mb * 1e6),
                round(min_free_mb * 1e6),
            )
        except (OSError, FileExistsError) as exc:
            self.get_logger().error(f"cannot record: {exc}")
            raise SystemExit(1) from None
        self._warned_free = False
        self._full: str = ""
        self._recording: dict[str, object] = {}
        self._skipped: set[str] = set()
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # sim time stops while lockstep waits
        self.create_timer(self.discovery_period, self._discover, clock=wall)
        self.create_timer(flush_period, self._flush, clock=wall)
        self._discover()
        self.get_logger().info(f"recording to {path}")

    def _custom_shares(self) -> list[Path]:
        shares = []
        for pkg in CUSTOM_MESSAGE_PACKAGES:
            try:
                shares.append(Path(get_package_share_directory(pkg)))
            except PackageNotFoundError:
                self.get_logger().warning(f"{pkg} is not installed; its topics cannot be recorded")
        return shares

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recording or topic in self._skipped:
                continue
            if self._exclude and self._exclude.search(topic):
                self._skipped.add(topic)
                continue
            if len(types) != 1 or not self.bag.knows(types[0]):
                self.get_logger().warning(f"not recording {topic}: type {types} is unknown here")
                self._skipped.add(topic)
                continue
            offered = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offered:
                continue  # only subscribers so far; look again when a publisher appears
            self._subscribe(topic, types[0], offered)

    def _subscribe(self, topic: str, type_name: str, offered: list[QoSProfile]) -> None:
        self.bag.add_topic(topic, type_name, [to_bag_qos(p) for p in offered])

        def write(data: bytes, topic: str = topic) -> None:
            try:
                self.bag.write(topic, self.get_clock().now().nanoseconds, data)
            except OSError as exc:  # BagFull, or the disk filled by someone else
                self._stop(exc)

        self._recording[topic] = self.create_subscription(
            message_class(type_name),
            topic,
            write,
            subscription_qos(offered, self.depth),
            raw=True,
        )
        self.get_logger().info(f"recording {topic} [{type_name}]")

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
