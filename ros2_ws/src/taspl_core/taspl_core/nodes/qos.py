"""The QoS profiles of the graph, for every package's nodes (taspl_sim and taspl_teleop too)."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data

RELIABLE = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
"""Commands, corrections, status: reliable and volatile, so it matches reliable publishers
of either durability; deep enough that a lockstep loop drops nothing."""
LOCKSTEP = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""Every sample of a lockstep loop arrives, late joiners included: a state or joint state
published before a reader matched is still delivered, or the loop would wait forever."""
SENSOR = qos_profile_sensor_data
"""Streams where only the newest sample matters (mocap and joint states in real time, joy)."""
LATCHED = QoSProfile(
    depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""What is published once and holds (the task's reference path): a viewer that connects
later still gets it."""
