"""What the learner publishes for a person watching (docs/viewer.md) rather than for the
loop: o_des on /taspl/desired, f's prediction of each state on /taspl/prediction, each
episode's path of o on /taspl/observed_path and the task's reference path, latched, on
/taspl/reference_path; and, when the agent switches itself (a detected change of the
dynamics, f settled again), a log line and a DiagnosticStatus on /diagnostics."""

from __future__ import annotations

from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from std_msgs.msg import Header

from taspl_core.nodes import qos
from taspl_msgs.msg import TaskState

O_PLANE = "taspl_o"
"""The frame of paths in the plane of o's first two dims (the puck's x_p, y_p; the car's
x, xdot): the reference and each episode's path, drawn together in Foxglove's 3D panel."""


def o_plane_path(points: np.ndarray, stamp: Any) -> Path:
    path = Path(header=Header(stamp=stamp, frame_id=O_PLANE))
    for x, y, *_ in np.asarray(points, dtype=float):
        pose = PoseStamped(header=path.header)
        pose.pose.position.x, pose.pose.position.y = float(x), float(y)
        path.poses.append(pose)
    return path


class LearnerViews:
    def __init__(self, node: Node, task: Any) -> None:
        spec = task.spec
        self.node = node
        self.desired_pub = node.create_publisher(TaskState, "/taspl/desired", qos.RELIABLE)
        self.prediction_pub = node.create_publisher(TaskState, "/taspl/prediction", qos.RELIABLE)
        self.path_pub = node.create_publisher(Path, "/taspl/observed_path", qos.RELIABLE)
        self.diagnostics_pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self.per_tick = (self.desired_pub, self.prediction_pub)
        """What a lockstep start waits for the recorder to read (wait_for_recorder)."""
        self._fields = {
            "names": list(spec.state_names),
            "units": list(spec.state_units or []),
            "observed": list(spec.observed),
        }
        names = [spec.state_names[i] for i in spec.observed]
        units = [spec.state_units[i] for i in spec.observed] if spec.state_units else []
        self._o_fields = {"names": names, "units": units, "observed": list(range(len(names)))}
        if (reference := getattr(task, "reference", None)) is not None:
            latched = node.create_publisher(Path, "/taspl/reference_path", qos.LATCHED)
            latched.publish(o_plane_path(reference.points, node.get_clock().now().to_msg()))

    def desired(self, header: Any, o_des: np.ndarray) -> None:
        o = [float(v) for v in o_des]
        self.desired_pub.publish(TaskState(header=header, s=o, **self._o_fields))

    def prediction(self, header: Any, predicted: np.ndarray | None) -> None:
        """f's prediction of the state stamped `header`, made a tick before (if any)."""
        if predicted is not None:
            s_hat = [float(v) for v in predicted]
            self.prediction_pub.publish(TaskState(header=header, s=s_hat, **self._fields))

    def episode_path(self, points: np.ndarray | None) -> None:
        if points is not None:
            self.path_pub.publish(o_plane_path(points, self.node.get_clock().now().to_msg()))

    def announce(self, agent: Any) -> None:
        """The agent's notice of a switch it made itself, if any: logged (a warning for a
        detected change) and on /diagnostics (WARN while f relearns), then cleared."""
        if (notice := agent.notice) is None:
            return
        agent.notice = None
        relearning = agent.mode != "execute"
        if relearning:  # one severity per call site: rclpy's logger insists
            self.node.get_logger().warning(notice)
        else:
            self.node.get_logger().info(notice)
        detector = agent.detector
        values = {"mode": agent.mode, "changes_detected": agent.changes_detected}
        if detector is not None:
            values |= {"cusum": f"{detector.statistic:.2f}", "baseline_log_error": detector.median}
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if relearning else DiagnosticStatus.OK,
            name=self.node.get_name(),
            message=notice,
            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.diagnostics_pub.publish(msg)
