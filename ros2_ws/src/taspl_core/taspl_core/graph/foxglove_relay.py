"""The graph's topics served live over the Foxglove WebSocket protocol (foxglove-sdk), for
the pip world where the C++ foxglove_bridge cannot be installed.

Each ROS topic is one channel: message encoding `cdr` (the bytes as they came off DDS),
schema encoding `ros2msg` holding the full message definition (the type's own and every
type it uses, as MCAP stores it), so Foxglove decodes taspl_msgs without the workspace.
No ROS here: viewer_bridge hands over the raw CDR and asks which topics a viewer wants,
so nothing is taken off DDS for a topic nobody watches.
"""

from __future__ import annotations

import ipaddress
import socket
import threading
from collections import Counter
from dataclasses import dataclass

import foxglove
from foxglove.websocket import ChannelView, Client, ServerListener
from rosbags.typesys.store import Typestore

from taspl_core.method.settings import setting

LOOPBACK_NAMES = ("localhost",)


@dataclass(frozen=True, kw_only=True)
class ViewerBridgeSettings:
    """The viewer_bridge node's parameters, each with its default and why."""

    address: str = setting("127.0.0.1", "address to serve on (a loopback one unless allow_network)")
    port: int = setting(8765, "TCP port of the WebSocket server (Foxglove's default; 0: any free)")
    allow_network: bool = setting(
        False, "serve on an address other hosts reach: anyone who reaches the port sees the run"
    )
    discovery_period: float = setting(0.5, "seconds between looks for new topics")
    queue_depth: int = setting(10, "subscription depth per topic (a viewer wants the newest)")
    exclude: str = setting("", "regular expression of topics not to serve")
    backlog: int = setting(1024, "messages kept per slow client; the oldest dropped past it")


def check_address(address: str, allow_network: bool) -> None:
    """Refuse to serve a run beyond this machine unless asked to (ValueError, one line)."""
    if address in LOOPBACK_NAMES:
        return
    try:
        loopback = ipaddress.ip_address(address).is_loopback
    except ValueError:
        raise ValueError(f"address {address!r} is not an IP address or 'localhost'") from None
    if not loopback and not allow_network:
        raise ValueError(
            f"address {address} serves the run to every host that reaches it; "
            "set allow_network:=true to mean that (docs/viewer.md)"
        )


class _Watchers(ServerListener):
    """How many client subscriptions each topic has (called on the server's thread)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.count: Counter[str] = Counter()

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.count[channel.topic] += 1

    def on_unsubscribe(self, client: Client, channel: ChannelView) -> None:
        with self.lock:
            self.count[channel.topic] -= 1


class FoxgloveRelay:
    """A Foxglove WebSocket server with one channel per advertised ROS topic."""

    def __init__(self, typestore: Typestore, cfg: ViewerBridgeSettings) -> None:
        check_address(cfg.address, cfg.allow_network)
        if not 0 <= cfg.port <= 65535:
            raise ValueError(f"port {cfg.port} is not a TCP port (0-65535)")
        self.typestore = typestore
        self._context = foxglove.Context()  # the SDK's global context stays the caller's
        self._watchers = _Watchers()
        self._channels: dict[str, foxglove.Channel] = {}
        try:
            self.server = foxglove.start_server(
                name="taspl viewer_bridge",
                host=cfg.address,
                port=cfg.port,
                server_listener=self._watchers,
                message_backlog_size=cfg.backlog,
                context=self._context,
            )
        except RuntimeError as exc:  # FoxgloveError: the port taken, an unknown host
            raise OSError(f"cannot serve on {cfg.address}:{cfg.port}: {exc}") from None
        self.address = cfg.address

    @property
    def url(self) -> str:
        host = self.address if ":" not in self.address else f"[{self.address}]"
        if host == "0.0.0.0":
            host = socket.gethostname()
        return f"ws://{host}:{self.server.port}"

    def knows(self, type_name: str) -> bool:
        return type_name in self.typestore.fielddefs

    def schema_text(self, type_name: str) -> str:
        """The ros2msg schema: the type's definition, then each type it uses."""
        text, _ = self.typestore.generate_msgdef(type_name, ros_version=2)
        return text

    def advertise(self, topic: str, type_name: str) -> None:
        schema = foxglove.Schema(
            name=type_name, encoding="ros2msg", data=self.schema_text(type_name).encode()
        )
        self._channels[topic] = foxglove.Channel(
            topic, schema=schema, message_encoding="cdr", context=self._context
        )

    def wanted(self) -> set[str]:
        """The advertised topics that at least one client subscribes to now."""
        with self._watchers.lock:
            return {topic for topic, n in self._watchers.count.items() if n > 0}

    def send(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        self._channels[topic].log(cdr, log_time=log_time_ns)

    def close(self) -> None:
        self.server.stop()
        for channel in self._channels.values():
            channel.close()
