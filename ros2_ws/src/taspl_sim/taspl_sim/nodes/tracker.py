"""tracker: mocap poses -> TaskState on /taspl/state, one per control period.

It knows only the task's rigid bodies and how the state follows from their
poses (the task definition's `measure`), so it runs unchanged on a real
OptiTrack / vrpn_mocap stream of PoseStamped (set mocap_namespace to
/vrpn_mocap and reliable to false). Velocities are filtered finite
differences; optional Gaussian noise models a worse tracker. Poses with
NaN/inf are rejected (one log line per run of them, counted) and never used.

vrpn_mocap stamps each body with its own clock unless `use_vrpn_timestamps`
is true, so a frame's bodies differ in stamp by a fraction of a millisecond:
each frame takes every body's sample nearest the first body's, within
`sync_tolerance_s` (taspl_sim.frames). Frames that lack a body are counted;
the counts, and which bodies have gone missing (said once in the log, and
once when they return), are on /diagnostics every `status_period_s`.
"""

from __future__ import annotations

import math
import struct
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, TransformStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile
from rclpy.serialization import deserialize_message

from taspl_core.nodes.node_main import YamlParameters, spin_node
from taspl_msgs.msg import TaskState
from taspl_sim.nodes.common import (
    LOCKSTEP_QOS,
    SENSOR_QOS,
    Rejections,
    declare,
    stamp_ns,
    task_state,
)
from taspl_sim.nodes.pose_cdr import read_pose_stamped
from taspl_sim.tasks.registry import make_task
from taspl_sim.tracking import BaseFrame, StateEstimator, pose_topic

PARAMETERS = {
    "task": "car_balance or object_pulling: which bodies and how they make the state",
    "variant": "the task's variant",
    "control_period_s": "one TaskState per this many seconds of stamp time",
    "mocap_namespace": "poses come from <namespace>/<body>/pose",
    "velocity_filter_tau_s": "time constant of the low-pass on finite differences; 0 = raw",
    "max_gap_s": "a longer gap between frames restarts the velocity estimate at zero",
    "noise_std": "Gaussian noise per state dim on the measured dims ([0.0] = none)",
    "noise_seed": "seed of that noise",
    "sync_tolerance_s": "the most the stamps of one frame's bodies may differ (each body's "
    "sample nearest the first body's is used)",
    "status_period_s": "wall seconds between DiagnosticArrays on /diagnostics",
    "reliable": "reliable transient-local QoS (lockstep) instead of sensor-data QoS",
    "state_topic": "where the TaskState goes",
    "base_in_mocap": "the robot base's pose in the mocap world, x y z qw qx qy qz: poses are "
    "measured in the base's frame (identity: the base at the mocap origin, as in the sim)",
    "mocap_frame": "the mocap world's frame, parent of base_frame on /tf_static",
    "base_frame": "the robot base's frame on /tf_static (lbr_fri_ros2_stack: lbr_link_0)",
}


STATIC_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
"""As tf2_ros's StaticTransformBroadcaster offers /tf_static: late joiners get it."""


class Tracker(Node):
    """ROS wiring around StateEstimator (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("tracker")
        p = declare(self, "tracker", PARAMETERS)
        self.task = make_task(p["task"], p["variant"])
        n = self.task.spec.state_dim
        noise = list(p["noise_std"])
        noise = noise * n if len(noise) == 1 else noise
        self.estimator = StateEstimator(
            self.task,
            p["control_period_s"],
            tau=p["velocity_filter_tau_s"],
            max_gap=p["max_gap_s"],
            noise_std=noise,
            seed=p["noise_seed"],
            sync_ns=round(p["sync_tolerance_s"] * 1e9),
        )
        self.base = BaseFrame(p["base_in_mocap"])
        self._publish_base(p["base_in_mocap"], p["mocap_frame"], p["base_frame"])
        self.rejections = Rejections(self, "~/rejected_poses", "pose")
        qos = LOCKSTEP_QOS if p["reliable"] else SENSOR_QOS
        self.state_pub = self.create_publisher(TaskState, p["state_topic"], qos)
        for body in self.task.tracked_bodies:
            self.create_subscription(
                PoseStamped,
                pose_topic(p["mocap_namespace"], body),
                lambda data, b=body: self._on_pose(b, data),
                qos,
                raw=True,  # read straight from the bytes (pose_cdr): less CPU a pose
            )
        self.max_gap_ns = round(p["max_gap_s"] * 1e9)
        self.last_seen: dict[str, int] = {}
        self.missing: set[str] = set()
        self.status_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # lockstep sim time may stand still
        self.create_timer(p["status_period_s"], self._publish_status, clock=steady)
        self.get_logger().info(
            f"tracking {self.task.name} from {list(self.task.tracked_bodies)} under "
            f"{p['mocap_namespace']} -> {p['state_topic']} every {p['control_period_s']} s"
        )

    def _on_pose(self, body: str, data: bytes) -> None:
        try:
            pose = read_pose_stamped(data)
        except struct.error:
            return self.rejections.reject(f"{body}: a PoseStamped cut short ({len(data)} bytes)")
        if pose is None:  # an encoding read_pose_stamped does not know: rclpy's own reader
            try:
                msg = deserialize_message(data, PoseStamped)
            except RuntimeError:  # rclpy's RMWError: bytes it cannot read either
                return self.rejections.reject(f"{body}: an unreadable PoseStamped")
            p, o = msg.pose.position, msg.pose.orientation
            pose = stamp_ns(msg.header.stamp), (p.x, p.y, p.z), (o.w, o.x, o.y, o.z)
        t_ns, xyz, wxyz = pose
        position, quat = np.array(xyz), np.array(wxyz)
        norm = float(np.linalg.norm(quat))
        if not (all(map(math.isfinite, xyz)) and math.isfinite(norm) and norm > 0.5):
            return self.rejections.reject(f"{body}: NaN/inf or no rotation")
        self.rejections.accepted()
        self.last_seen[body] = max(t_ns, self.last_seen.get(body, t_ns))
        position, quat = self.base.apply(position, quat / norm)
        for est in self.estimator.add(body, t_ns, position, quat):
            self.state_pub.publish(task_state(self.task.spec, est.s, est.stamp_ns))

    def _publish_base(self, pose: list[float], parent: str, child: str) -> None:
        """The mocap world -> robot base transform on /tf_static, for tools (RViz, tf2)."""
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:  # the pip set-up has no tf2_msgs; a Jazzy install does
            self.get_logger().info(
                "tf2_msgs is not installed: the base transform is not on /tf_static"
            )
            return
        t = TransformStamped(child_frame_id=child)
        t.header.frame_id, t.header.stamp = parent, self.get_clock().now().to_msg()
        tr, ro = t.transform.translation, t.transform.rotation
        tr.x, tr.y, tr.z, ro.w, ro.x, ro.y, ro.z = (float(v) for v in pose)
        self._tf_pub = self.create_publisher(TFMessage, "/tf_static", STATIC_QOS)
        self._tf_pub.publish(TFMessage(transforms=[t]))

    def _publish_status(self) -> None:
        """Frames used and lost, and the bodies missing: a body is missing when the newest
        pose of any body is more than max_gap_s newer than its own (or it never came)."""
        newest = max(self.last_seen.values(), default=None)
        if newest is not None:
            now_missing = {
                b for b in self.task.tracked_bodies
                if newest - self.last_seen.get(b, -self.max_gap_ns - 1) > self.max_gap_ns
            }  # fmt: skip
            for body in sorted(now_missing - self.missing):
                self.get_logger().warning(f"no poses of {body!r}: is it tracked and published?")
            for body in sorted(self.missing - now_missing):
                self.get_logger().info(f"poses of {body!r} again")
            self.missing = now_missing
        values = {
            "frames": self.estimator.frames,
            "dropped_frames": self.estimator.dropped,
            "rejected_poses": self.rejections.count,
            "missing_bodies": ",".join(sorted(self.missing)),
        }
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.missing else DiagnosticStatus.OK,
            name=self.get_name(),
            message=f"missing {', '.join(sorted(self.missing))}" if self.missing else "tracking",
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.status_pub.publish(msg)


def main(argv: list[str] | None = None) -> None:
    sys.exit(
        spin_node(Tracker, "tracker", __doc__, argv, (YamlParameters("taspl_sim", PARAMETERS),))
    )
