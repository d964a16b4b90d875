"""geometry_msgs/PoseStamped as CDR bytes, packed and read in one struct call each.

The sim publishes a mocap pose per tracked body every 10 ms of simulated time,
most of its messages. rclpy publishes ready bytes about four times faster than
a message object, whose fields it converts one by one (1.4 us against 5.9 us
a publish, measured with nobody subscribed), and a subscriber cannot tell the
two apart: the bytes are what rclpy would have serialised, bar the padding,
zeros here (tests/sim/test_pose_cdr.py compares them with rclpy's own). The
tracker takes the poses as bytes too (a raw subscription), for less than half the
CPU a pose of rclpy's message object (`python -m taspl_sim.benchmarks`).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence

ENCAPSULATION = b"\x00\x01\x00\x00"
"""CDR, little endian (what Fast DDS writes on x86 and ARM)."""

PosePacker = Callable[[int, int, Sequence[float], Sequence[float]], bytes]
PoseRead = tuple[int, tuple[float, float, float], tuple[float, float, float, float]]
"""(stamp ns, position xyz, quaternion wxyz)."""

_BYTE_ORDER = {b"\x00\x01": "<", b"\x00\x00": ">"}
"""Plain CDR (XCDR1) little and big endian: what Fast DDS and Cyclone DDS write by default."""
_STAMP = {order: struct.Struct(f"{order}iII") for order in _BYTE_ORDER.values()}
_POSE = {order: struct.Struct(f"{order}7d") for order in _BYTE_ORDER.values()}


def pose_stamped_packer(frame_id: str) -> PosePacker:
    """pack(sec, nanosec, position xyz, quaternion wxyz as MuJoCo gives it) -> CDR bytes.

    Layout after the encapsulation: int32 sec, uint32 nanosec, the frame id as
    uint32 length (with its NUL) and bytes, padding to 8, then 7 float64
    (position x y z, orientation x y z w).
    """
    frame = frame_id.encode() + b"\0"
    pad = -(8 + 4 + len(frame)) % 8
    layout = struct.Struct(f"<4siII{len(frame)}s{pad}x7d")

    def pack(sec: int, nanosec: int, p: Sequence[float], q: Sequence[float]) -> bytes:
        return layout.pack(
            ENCAPSULATION, sec, nanosec, len(frame), frame, p[0], p[1], p[2], q[1], q[2], q[3], q[0]
        )

    return pack


def read_pose_stamped(data: bytes) -> PoseRead | None:
    """The stamp and pose of PoseStamped CDR bytes (any frame id), or None for an encoding
    this does not read (XCDR2), which the caller gives to rclpy's deserialize_message.
    Bytes cut short raise struct.error."""
    order = _BYTE_ORDER.get(bytes(data[:2]))
    if order is None:
        return None
    sec, nanosec, frame_len = _STAMP[order].unpack_from(data, 4)
    start = 12 + frame_len
    start += -start % 8  # the float64s align to 8 from the end of the encapsulation
    px, py, pz, qx, qy, qz, qw = _POSE[order].unpack_from(data, 4 + start)
    return sec * 1_000_000_000 + nanosec, (px, py, pz), (qw, qx, qy, qz)
