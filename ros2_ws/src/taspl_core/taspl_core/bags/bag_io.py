"""rosbag2 bags (MCAP, metadata version 9) written and read with rosbags.

No ROS here: the recorder node hands over serialized CDR bytes as they came
off DDS, and everything offline (bag_info, recovery, retraining) reads bags
with the same type store, so a bag written here opens in `ros2 bag` on any
Jazzy machine that has taspl_msgs built.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.interfaces import MessageDefinitionFormat, Qos
from rosbags.rosbag2 import Reader, ReaderError, StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from taspl_core.method.settings import setting

BAG_VERSION = 9
CHUNK_BYTES = 2**20
"""rosbags keeps up to this much of a bag in memory before it writes a chunk."""
INDEX_BYTES = 2**18
"""Room kept for a bag's summary and metadata.yaml, so closing it always fits."""
CHECK_EVERY_BYTES = 2**15
"""The free space is looked at again after this much more data."""


def make_typestore(package_shares: Iterable[Path] = ()) -> Typestore:
    """The ROS 2 Jazzy types plus the `msg/*.msg` of each given `share/<pkg>` folder."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types: dict[str, Any] = {}
    for share in package_shares:
        for msg_file in sorted(Path(share, "msg").glob("*.msg")):
            types.update(
                get_types_from_msg(msg_file.read_text(), f"{share.name}/msg/{msg_file.stem}")
            )
    store.register(types)
    return store


@dataclass(frozen=True, kw_only=True)
class RecorderSettings:
    """The recorder node's parameters, each with its default and why."""

    output: str = setting("", "bag folder to create; empty: bags/taspl_<date>_<time>")
    discovery_period: float = setting(0.2, "seconds between looks for new topics")
    flush_period: float = setting(1.0, "seconds between flushes to disk (bounds a SIGKILL's loss)")
    queue_depth: int = setting(1000, "subscription depth per topic")
    exclude: str = setting("", "regular expression of topics not to record")
    max_bag_size_mb: float = setting(0.0, "stop at this bag size, closing it whole (0: none)")
    min_free_mb: float = setting(
        0.0, "stop while the disk has this much free (never less than closing the bag takes)"
    )
    warn_free_mb: float = setting(500.0, "warn once when the disk has less free than this")


class BagFull(OSError):
    """The bag must stop taking messages (the disk nearly full, or max_bytes reached); what
    it holds can still be closed into a whole bag."""


class BagWriter:
    """A bag being recorded; `flush` bounds what a SIGKILL can lose.

    It stops (BagFull) while the disk still has room for the chunk in memory and the
    bag's index, so a full disk ends in a whole bag, readable without --recover.
    """

    def __init__(
        self, path: Path, typestore: Typestore, max_bytes: int = 0, min_free_bytes: int = 0
    ) -> None:
        """`max_bytes`: stop at this bag size (0: no limit); `min_free_bytes`: stop when the
        disk has less free (never below a chunk and the index, CHUNK_BYTES + INDEX_BYTES)."""
        self.path = Path(path)
        self.typestore = typestore
        self.max_bytes = max_bytes
        self.min_free_bytes = min_free_bytes
        self._writer: Any = None
        self._connections: dict[str, Any] = {}
        self.counts: dict[str, int] = {}
        self._written = 0
        self._unchecked = 0
        self._closed = False
        self.check_room()  # before the bag exists: a nearly full disk leaves no half bag
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()

    @property
    def bytes(self) -> int:
        """The bag's size once closed, near enough: what it was given so far."""
        return self._written

    def free_bytes(self) -> int:
        where = self.path if self.path.exists() else self.path.parent
        return shutil.disk_usage(where if where.exists() else Path.cwd()).free

    def closing_bytes(self) -> int:
        """What closing the bag still writes: the chunk in memory (up to CHUNK_BYTES), the
        index of every chunk so far (rosbags keeps it until the end), and INDEX_BYTES."""
        storage = self._writer.storage if self._writer is not None else None
        index = sum(len(rec.getvalue()) for rec in getattr(storage, "chunks", ()))
        return CHUNK_BYTES + index + INDEX_BYTES

    def check_room(self) -> None:
        """BagFull if the bag must stop now."""
        self._unchecked = 0
        if self.max_bytes and self._written >= self.max_bytes:
            raise BagFull(f"bag {self.path} reached its limit of {self.max_bytes / 1e6:.1f} MB")
        keep = max(self.min_free_bytes, self.closing_bytes())
        if (free := self.free_bytes()) < keep:
            raise BagFull(
                f"disk nearly full under {self.path} ({free / 1e6:.1f} MB free, "
                f"{keep / 1e6:.1f} MB kept to close the bag)"
            )

    def knows(self, msgtype: str) -> bool:
        return msgtype in self.typestore.fielddefs

    def add_topic(self, topic: str, msgtype: str, qos: Sequence[Qos] = ()) -> None:
        if not self.knows(msgtype):
            raise KeyError(f"{msgtype}: no definition in the type store")
        self._connections[topic] = self._writer.add_connection(
            topic, msgtype, typestore=self.typestore, offered_qos_profiles=list(qos)
        )
        self.counts[topic] = 0

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def write(self, topic: str, timestamp_ns: int, cdr: bytes | memoryview) -> None:
        """Add one message; BagFull (and the message not added) when the bag must stop."""
        if self._unchecked + len(cdr) > CHECK_EVERY_BYTES:
            self.check_room()
        self._writer.write(self._connections[topic], timestamp_ns, cdr)
        self.counts[topic] += 1
        self._written += len(cdr)
        self._unchecked += len(cdr)

    def flush(self) -> None:
        """Close the pending MCAP chunk and push it to disk.

        rosbags keeps up to 1 MiB in memory; after a flush everything written so
        far survives a SIGKILL and `bag_info --recover` gets it back.
        """
        storage = self._writer.storage
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
        if storage is not None:
            storage.bio.flush()

    def close(self) -> None:
        """Write the rest, the index and metadata.yaml (once; later calls do nothing)."""
        if not self._closed and self._writer is not None:
            self._closed = True
            self._writer.close()


@dataclass
class TopicInfo:
    topic: str
    msgtype: str
    count: int
    qos: list[Qos] = field(default_factory=list)


@dataclass
class BagInfo:
    path: Path
    duration_s: float
    start_ns: int
    end_ns: int
    size_bytes: int
    topics: list[TopicInfo]

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics)

    def format(self) -> str:
        lines = [
            f"Bag:      {self.path}",
            f"Size:     {self.size_bytes / 1e6:.2f} MB",
            f"Duration: {self.duration_s:.3f} s",
            f"Messages: {self.message_count}",
            "Topics:",
        ]
        width = max((len(t.topic) for t in self.topics), default=0)
        for t in sorted(self.topics, key=lambda t: t.topic):
            lines.append(f"  {t.topic:<{width}}  {t.count:>8}  {t.msgtype}")
        return "\n".join(lines)


class BagError(ValueError):
    """A bag that cannot be read; one line naming it, and the way out if it was cut off."""


@contextmanager
def _reading(path: Path) -> Iterator[Reader]:
    """A Reader on `path`; whatever a missing, damaged or cut-off bag raises becomes one
    BagError line."""
    path = Path(path)
    try:
        with Reader(path) as reader:
            yield reader
    except (ReaderError, McapError, EOFError, KeyError, ValueError, OSError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        hint = ""
        if path.is_dir() and not (path / "metadata.yaml").exists():
            hint = (
                f"; no metadata.yaml: if the recorder was killed, run bag_info --recover {path} OUT"
            )
        elif path.is_dir():
            hint = f"; if it was cut off, bag_info --recover {path} OUT saves what it holds"
        raise BagError(f"cannot read bag {path}: {reason}{hint}") from None


def bag_info(path: Path) -> BagInfo:
    path = Path(path)
    with _reading(path) as reader:
        topics = [
            TopicInfo(c.topic, c.msgtype, c.msgcount, list(c.ext.offered_qos_profiles))
            for c in reader.connections
        ]
        size = sum(p.stat().st_size for p in path.iterdir() if p.is_file())
        return BagInfo(
            path, reader.duration / 1e9, reader.start_time, reader.end_time, size, topics
        )


def read_messages(
    paths: Iterable[Path], topics: Sequence[str], typestore: Typestore
) -> Iterator[tuple[str, int, Any]]:
    """(topic, timestamp_ns, message) of the given topics, bag after bag, in time order."""
    for path in paths:
        with _reading(Path(path)) as reader:
            wanted = [c for c in reader.connections if c.topic in topics]
            store = recorded_typestore(wanted, typestore)
            for conn, timestamp, raw in reader.messages(connections=wanted):
                yield conn.topic, timestamp, store.deserialize_cdr(raw, conn.msgtype)


def recorded_typestore(connections: Sequence[Any], typestore: Typestore) -> Typestore:
    """The types as the bag recorded them where it holds their definitions, else
    `typestore`'s: a bag from before a message grew a field (TaskState's `units`) still
    reads, its messages without that field."""
    return typestore_with(
        {
            conn.msgtype: conn.msgdef.data
            for conn in connections
            if conn.msgdef.format == MessageDefinitionFormat.MSG and conn.msgdef.data
        },
        typestore,
    )


def typestore_with(definitions: dict[str, str], typestore: Typestore) -> Typestore:
    """`typestore` with the types of `definitions` (msgtype -> ros2msg text, dependencies
    included, as bags store them) in place of its own; itself if they are the same."""
    recorded: dict[str, Any] = {}
    for msgtype, text in definitions.items():
        recorded.update(get_types_from_msg(text, msgtype))
    if all(typestore.fielddefs.get(name) == fields for name, fields in recorded.items()):
        return typestore
    store = get_typestore(Stores.EMPTY)
    store.register(recorded)
    store.register({k: v for k, v in typestore.fielddefs.items() if k not in recorded})
    return store


def bag_topics(path: Path) -> dict[str, str]:
    with _reading(Path(path)) as reader:
        return {c.topic: c.msgtype for c in reader.connections}


def recover(damaged: Path, output: Path, typestore: Typestore) -> BagInfo:
    """Rewrite the complete chunks of an MCAP file cut off mid-write as a new bag.

    A recorder killed without closing leaves an MCAP file without its summary
    and a bag folder without metadata.yaml; rosbags cannot open that, but the
    records before the cut are intact. They are read with the independent
    `mcap` reader and written again, with their QoS, into `output`.
    """
    damaged = Path(damaged)
    mcap_file = next(damaged.glob("*.mcap"), None) if damaged.is_dir() else damaged
    if mcap_file is None or not mcap_file.exists():
        raise FileNotFoundError(f"no .mcap file at {damaged}")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    writer = None
    try:
        with mcap_file.open("rb") as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        if writer is None:  # the schemas come first: write with the recorded types
                            writer = BagWriter(output, _schema_typestore(schemas, typestore))
                        channel = channels[record.channel_id]
                        if not writer.has_topic(channel.topic):
                            dumped = channel.metadata.get("offered_qos_profiles", "")
                            qos = parse_qos(dumped) if dumped else []
                            writer.add_topic(channel.topic, schemas[channel.schema_id].name, qos)
                        writer.write(channel.topic, record.log_time, record.data)
            except (McapError, EOFError, ValueError, KeyError):
                pass  # the cut: everything before it has been copied
    finally:
        (writer or BagWriter(output, typestore)).close()
    return bag_info(output)


def _schema_typestore(schemas: dict[int, Schema], typestore: Typestore) -> Typestore:
    """The types of an MCAP file's ros2msg schemas over `typestore`'s."""
    return typestore_with(
        {s.name: s.data.decode() for s in schemas.values() if s.encoding == "ros2msg" and s.data},
        typestore,
    )
