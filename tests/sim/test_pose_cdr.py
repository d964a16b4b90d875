"""The sim's packed mocap poses are what rclpy serialises (its padding bytes are whatever
memory held, ours are zeros: the same message, the same length)."""

from __future__ import annotations

import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message

from taspl_sim.nodes.pose_cdr import pose_stamped_packer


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
