"""An independent client of the Foxglove WebSocket protocol (websockets, not foxglove-sdk),
and a CDR decoder built only from the schemas a server advertises (rosbags on an empty
type store): what Foxglove itself gets, without the workspace's message packages.

Protocol: https://github.com/foxglove/ws-protocol (spec/spec.md): JSON text frames for
control (serverInfo, advertise, subscribe), binary frames for data (opcode 1, u32
subscription id, u64 log time, payload)."""

from __future__ import annotations

import asyncio
import json
import re
import struct
from dataclasses import dataclass, field
from typing import Any

import websockets
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SUBPROTOCOL = "foxglove.sdk.v1"
"""ws-protocol as foxglove-sdk 0.30 names it (it refuses the older foxglove.websocket.v1)."""
MESSAGE_DATA = 0x01
SEPARATOR = re.compile(r"^=+\s*$", re.M)


def decoder_from_schemas(channels: list[dict]) -> Any:
    """A type store of exactly the advertised ros2msg schemas (each schema: the type's
    definition, then `MSG: pkg/Name` sections for the types it uses)."""
    store = get_typestore(Stores.EMPTY)
    types: dict[str, Any] = {}
    for channel in channels:
        assert channel["schemaEncoding"] == "ros2msg", channel
        parts = SEPARATOR.split(channel["schema"])
        types.update(get_types_from_msg(parts[0], channel["schemaName"]))
        for part in parts[1:]:
            header, _, body = part.strip().partition("\n")
            name = header.removeprefix("MSG: ").strip()
            if "/msg/" not in name:
                name = name.replace("/", "/msg/", 1)
            types.update(get_types_from_msg(body, name))
    store.register(types)
    return store


@dataclass
class FoxgloveClient:
    """Connect, collect the server's advertisements, subscribe, gather binary messages."""

    url: str
    server_info: dict = field(default_factory=dict)
    channels: dict[str, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    closed: bool = False
    _subs: dict[int, str] = field(default_factory=dict)

    async def __aenter__(self) -> FoxgloveClient:
        self.ws = await websockets.connect(self.url, subprotocols=[SUBPROTOCOL], max_size=None)
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.ws.close()

    async def send_json(self, message: Any) -> None:
        await self.ws.send(message if isinstance(message, str | bytes) else json.dumps(message))

    def _take(self, frame: str | bytes) -> None:
        if isinstance(frame, bytes):
            if frame[0] == MESSAGE_DATA:
                sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                topic = self._subs[sub_id]
                self.messages.setdefault(topic, []).append((log_time, frame[13:]))
            return
        message = json.loads(frame)
        if message["op"] == "serverInfo":
            self.server_info = message
        elif message["op"] == "advertise":
            for channel in message["channels"]:
                self.channels[channel["topic"]] = channel

    async def receive_for(self, seconds: float) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + seconds
        while (left := end - loop.time()) > 0:
            try:
                self._take(await asyncio.wait_for(self.ws.recv(), left))
            except TimeoutError:
                return
            except websockets.ConnectionClosed:  # the server may drop a client that misbehaves
                self.closed = True
                return

    async def wait_for_channels(self, topics: set[str], timeout: float) -> None:
        loop = asyncio.get_running_loop()
        end = loop.time() + timeout
        while not topics <= self.channels.keys():
            if loop.time() > end:
                raise TimeoutError(f"not advertised: {sorted(topics - self.channels.keys())}")
            await self.receive_for(0.2)

    async def subscribe(self, topics: list[str]) -> None:
        subs = []
        for topic in topics:
            sub_id = len(self._subs) + 1
            self._subs[sub_id] = topic
            subs.append({"id": sub_id, "channelId": self.channels[topic]["id"]})
        await self.send_json({"op": "subscribe", "subscriptions": subs})

    async def flood(self, topic: str, ids: range) -> None:
        """Subscribe to one topic under every id of `ids` in one message, as a careless client
        might; its messages, if the server sends them, are kept under that topic."""
        self._subs.update(dict.fromkeys(ids, topic))
        channel = self.channels[topic]["id"]
        subs = [{"id": i, "channelId": channel} for i in ids]
        await self.send_json({"op": "subscribe", "subscriptions": subs})
