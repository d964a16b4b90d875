"""cartesian_controller: discrete end-effector steps -> joint position commands, with a watchdog.

Each `StepCommand` on /taspl/step moves the Cartesian target by its delta,
clamped to the task's workspace, and `taspl_core.robot.CartesianStepper`
(DLS IK within joint and speed limits) turns it into one joint position
command on /forward_position_controller/commands (Float64MultiArray, one
value per joint in `joint_names` order, as ros2_control's
forward_command_controller and lbr_fri_ros2_stack take it). The target is
also published as a PoseStamped on `target_topic`, for arms driven by a
Cartesian controller (fzi cartesian_motion_controller's target_frame).

One command per step command and none otherwise - so a simulator in
lockstep advances exactly once per step. Safety, in `taspl_core.robot.step_gate.StepGate`
(no ROS, unit-tested): a step with an action index outside the task's set, a
non-finite delta or a delta that is not the action's, is refused, and so is
every step while a node not in `trusted_publishers` publishes on the step topic
(taspl_core.robot.publisher_trust); in real time a step sooner than
`min_step_interval` periods after the last is refused and each command's joint
budget is the share of a period since the last one (speed per second); no
command is computed from joint states older than `stale_periods` control
periods (a step that finds them so waits that long for fresh ones, then is
dropped); without step commands or fresh joint states the controller holds
(it sends nothing: the position controller keeps the last command, i.e.
the arm stays where it is), logs one line and flags `holding` in its
status on /diagnostics. Leaving a hold, or when the measured joints are
further than `resync_tolerance_rad` from the last command (the simulator
reset the episode, someone moved the arm), it restarts from the measured
joints, so a command never jumps away from where the arm really is.
In lockstep there is no watchdog (the world waits for the command): each
step is computed from the joint states stamped like it (the period it
answers), waiting for them, and the first step after a reset restarts from
the measured joints, so a lockstep run is repeatable.
"""

from __future__ import annotations

import sys
import time
from collections import deque
from dataclasses import fields
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from taspl_core.method.settings import from_flat
from taspl_core.nodes import qos
from taspl_core.nodes.node_main import declare_settings, spin_node
from taspl_core.nodes.trusted_topic import TrustedTopic
from taspl_core.robot import CartesianStepper, DlsIk, IiwaKinematics, StepResult
from taspl_core.robot.step_gate import ControllerSettings, RejectedStep, StepGate, task_geometry
from taspl_msgs.msg import StepCommand

RELIABLE, LATCHED = qos.RELIABLE, qos.LOCKSTEP
"""Joint commands always (a transient-local offer matches every reader, the sim's lockstep
subscription included); joint states in lockstep (the sim's first state predates us)."""


class CartesianController(Node):
    """ROS wiring around StepGate (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("cartesian_controller")
        cfg = from_flat(ControllerSettings(), declare_settings(self, ControllerSettings()))
        p = {f.name: getattr(cfg, f.name) for f in fields(cfg)}  # typed: a YAML 1 for a float
        self.joint_names = list(p["joint_names"])
        period = 1.0 / p["control_rate"]
        workspace, actions, steps = task_geometry(p["task"], p["variant"])
        ik = DlsIk(IiwaKinematics(model=p["robot_model"]))
        stepper = CartesianStepper(workspace, period, ik=ik, speed_scale=p["speed_scale"])
        self.gate = StepGate(
            stepper,
            actions,
            steps,
            stale_after_s=p["stale_periods"] * period,
            resync_tolerance=p["resync_tolerance_rad"],
            delta_tolerance=p["delta_tolerance_m"],
            lockstep=p["lockstep"],
            min_interval_s=p["min_step_interval"] * period,
        )
        self.frame_id = p["frame_id"]
        self.counters = dict.fromkeys(
            (
                "commands",
                "clamped",
                "joint_states",
                "bad_action",
                "bad_delta",
                "too_soon",
                "bad_joint_states",
            ),
            0,
        )
        self.compute_s: deque[float] = deque(maxlen=1000)
        self._waiting_stamp = Time()
        self._cmd_pub = self.create_publisher(Float64MultiArray, p["command_topic"], LATCHED)
        self._target_pub = (
            self.create_publisher(PoseStamped, p["target_topic"], RELIABLE)
            if p["target_topic"]
            else None
        )
        self._status_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        joint_qos = LATCHED if p["lockstep"] else qos.SENSOR
        self._lockstep = p["lockstep"]
        self.create_subscription(
            JointState,
            p["joint_states_topic"],
            self._on_joint_state,
            joint_qos,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible),
        )
        self._trusted = TrustedTopic(self, p["step_topic"], p["trusted_publishers"], self._on_step)
        self.create_subscription(StepCommand, p["step_topic"], self._trusted.offer, RELIABLE)
        # Wall-clock timer: the status keeps coming while a lockstep simulator's clock waits.
        self.create_timer(
            p["status_period_s"], self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(
            f"cartesian controller for {p['task']} ({p['variant']}): {len(actions)} actions or "
            f"continuous steps up to {steps.scale:g} m {steps.where}, "
            f"workspace {np.round(workspace.lower, 3).tolist()}.."
            f"{np.round(workspace.upper, 3).tolist()}; {p['step_topic']} -> "
            f"{p['command_topic']}; {p['robot_model']} at {p['speed_scale']:g} of its speed limits"
        )

    def _on_incompatible(self, event: Any) -> None:
        self.counters["incompatible_joint_state_publishers"] = event.total_count
        self.get_logger().error(
            f"a /joint_states publisher's QoS does not match ({event.last_policy_kind.name}): "
            f"no joint states from it, so no motion. lockstep is {self._lockstep}: true for the "
            "sim in lockstep, false for the sim in realtime mode and real drivers"
        )

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _time_of(self, stamp: Time) -> float:
        """The gate's time of a message: its stamp in lockstep, else the node's clock now."""
        if self._lockstep:
            return stamp.sec + stamp.nanosec * 1e-9
        return self._now()

    def _on_joint_state(self, msg: JointState) -> None:
        index = {name: i for i, name in enumerate(msg.name)}
        try:
            q = np.array([msg.position[index[n]] for n in self.joint_names], dtype=float)
        except (KeyError, IndexError):
            q = None
        if q is None or not np.all(np.isfinite(q)):
            self.counters["bad_joint_states"] += 1
            self.get_logger().warning(
                f"/joint_states without finite positions for all of {self.joint_names}; ignored",
                throttle_duration_sec=2.0,
            )
            return
        self.counters["joint_states"] += 1
        start = time.perf_counter()
        result = self.gate.joint_state(q, self._time_of(msg.header.stamp))
        if result is not None:  # a step that was waiting for these joint states
            self._send(result, start, self._waiting_stamp)

    def _on_step(self, msg: StepCommand) -> None:
        delta = np.array([msg.delta.x, msg.delta.y, msg.delta.z])
        start = time.perf_counter()
        try:
            result = self.gate.step(int(msg.action), delta, self._time_of(msg.header.stamp))
        except RejectedStep as exc:
            self.counters[exc.key] += 1
            self.get_logger().warning(f"step refused: {exc}", throttle_duration_sec=2.0)
            return
        if result is None:
            self._waiting_stamp = msg.header.stamp
            self.get_logger().info(
                "step waits for fresh /joint_states (none yet, or too old)",
                throttle_duration_sec=2.0,
            )
            return
        self._send(result, start, msg.header.stamp)

    def _send(self, result: StepResult, start: float, stamp: Time) -> None:
        """Publish one joint command (and its target pose); `start`: when its compute began."""
        self.compute_s.append(time.perf_counter() - start)
        self._cmd_pub.publish(Float64MultiArray(data=result.q.tolist()))
        self.counters["commands"] += 1
        self.counters["clamped"] += int(result.clamped)
        if self._target_pub is not None:
            self._target_pub.publish(self._pose(result, stamp))

    def _pose(self, result: StepResult, stamp: Time) -> PoseStamped:
        pose = PoseStamped()
        pose.header.stamp = stamp if stamp.sec or stamp.nanosec else self.get_clock().now().to_msg()
        pose.header.frame_id = self.frame_id
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = result.target.tolist()
        rotation = self.gate.stepper.kin.fk(result.q).rotation
        o = pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(c) for c in Rotation.from_matrix(rotation).as_quat())
        return pose

    def _on_timer(self) -> None:
        reason = self.gate.watchdog(self._now())
        if reason is not None:
            self.get_logger().warning(f"holding the arm where it is: {reason}")
        self._publish_status()

    def _publish_status(self) -> None:
        values = {
            **self.counters,
            "holding": "true" if self.gate.holding else "false",
            "hold_reason": self.gate.hold_reason,
            "resyncs": self.gate.resyncs,
            "stale_state": self.gate.dropped_stale,
            "untrusted": self._trusted.refused,
        }
        if self.compute_s:
            values["compute_ms_median"] = f"{1e3 * float(np.median(self.compute_s)):.3f}"
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if self.gate.holding else DiagnosticStatus.OK,
            name=self.get_name(),
            message=self.gate.hold_reason or "tracking",
            values=[KeyValue(key=k, value=str(v)) for k, v in sorted(values.items())],
        )
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self._status_pub.publish(msg)


def main(args: list[str] | None = None) -> int:
    settings = (ControllerSettings(),)
    return spin_node(CartesianController, "cartesian_controller", __doc__, args, settings)


if __name__ == "__main__":
    sys.exit(main())
