"""The sim's packed mocap poses are what rclpy serialises (its padding bytes are whatever
memory held, ours are zeros: the same message, the same length), and the tracker reads
rclpy's bytes as rclpy would."""

from __future__ import annotations

import math
import struct

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message

from taspl_sim.nodes.pose_cdr import pose_stamped_packer, read_pose_stamped


@pytest.mark.parametrize("frame_id", ["world", "", "map", "a_longer_frame_name"])
def test_packed_pose_equals_rclpy_serialisation(frame_id: str) -> None:
    position, wxyz = (0.5, -0.25, 1.125), (0.9, 0.1, -0.2, 0.3)
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 345_000_000
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = position
    o = msg.pose.orientation
    o.w, o.x, o.y, o.z = wxyz
    packed = pose_stamped_packer(frame_id)(12, 345_000_000, position, wxyz)
    reference = serialize_message(msg)
    assert len(packed) == len(reference)
    assert packed[:16] == reference[:16]  # encapsulation, stamp, frame id length
    assert packed[-56:] == reference[-56:]  # position and orientation
    assert deserialize_message(packed, PoseStamped) == msg


@pytest.mark.parametrize("frame_id", ["world", "", "map", "a_longer_frame_name"])
def test_the_tracker_reads_what_rclpy_serialises(frame_id: str) -> None:
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 123_456_789
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 0.5, -0.25, 1e-300
    o = msg.pose.orientation
    o.w, o.x, o.y, o.z = 0.9, 0.1, -0.2, float("nan")
    stamp, xyz, wxyz = read_pose_stamped(serialize_message(msg))
    assert stamp == 7_123_456_789 and xyz == (0.5, -0.25, 1e-300)
    assert wxyz[:3] == (0.9, 0.1, -0.2) and math.isnan(wxyz[3])


def test_big_endian_is_read_and_other_encodings_are_left_to_rclpy() -> None:
    frame = b"map\0"
    big = struct.pack(">2s2xiII4s7d", b"\x00\x00", 3, 5, 4, frame, 1, 2, 3, 0.1, 0.2, 0.3, 0.9)
    assert read_pose_stamped(big) == (3_000_000_005, (1.0, 2.0, 3.0), (0.9, 0.1, 0.2, 0.3))
    xcdr2 = b"\x00\x07" + big[2:]
    assert read_pose_stamped(xcdr2) is None
    with pytest.raises(struct.error):
        read_pose_stamped(big[:30])
