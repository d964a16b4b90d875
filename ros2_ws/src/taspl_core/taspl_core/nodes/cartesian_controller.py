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
lockstep advances exactly once per step. Safety, in `StepGate` below (no
ROS, unit-tested): a step with an action index outside the task's set, a
non-finite delta or a delta that is not the action's, is refused; no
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
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from taspl_core.nodes.node_main import spin_node
from taspl_core.robot import CartesianStepper, StepResult, Workspace
from taspl_core.robot.task_registry import make_task
from taspl_msgs.msg import StepCommand

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""Joint commands always (a transient-local offer matches every reader, the sim's lockstep
subscription included); joint states in lockstep (the sim's first state predates us)."""

PARAMETERS = {
    "task": "task whose workspace and action set apply (an installed taspl_core.robot.task_registry plugin)",
    "lockstep": "read /joint_states reliable + transient-local as the lockstep sim sends them "
    "(false: sensor-data QoS, for real-time sims and real drivers)",
    "variant": "task variant (its workspace can differ, e.g. car_balance pivot_moved)",
    "joint_names": "the arm's joints, in command order, as /joint_states names them",
    "control_rate": "steps per second (Hz): a command moves each joint at most its speed limit"
    " / control_rate",
    "speed_scale": "fraction of the joint speed limits a command may use",
    "stale_periods": "joint states or step commands older than this many periods: hold",
    "resync_tolerance_rad": "measured joints this far from the last command: restart from them",
    "delta_tolerance_m": "a step's delta may differ from its action's by this much",
    "step_topic": "StepCommand input",
    "joint_states_topic": "JointState input (e.g. /lbr/joint_states for lbr_fri_ros2_stack)",
    "command_topic": "Float64MultiArray joint position output",
    "target_topic": "PoseStamped target output ('' for none)",
    "frame_id": "frame of the workspace and of the target pose",
    "status_period_s": "period of the watchdog check and of the DiagnosticArray on /diagnostics",
}


STAMP_TOLERANCE_S = 1e-6
"""Lockstep: joint states and the step answering them carry the same stamp (to rounding)."""


class RejectedStep(ValueError):
    """A step command that must not move the arm; `key` names its status counter."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(message)
        self.key = key


class StepGate:
    """Validation, staleness and resynchronisation around a CartesianStepper (no ROS).

    Times are seconds on one clock (the node's: simulated time when
    use_sim_time is set, so a lockstep simulator waiting for the learner is
    not "stale"). A valid step that finds the joint states stale (or none
    yet: a controller that has just started) waits for fresh ones for up to
    `stale_after_s`, newest step only, and then runs - or is dropped: a
    command is never computed from stale state, and a lockstep loop does not
    stall on a start-up race.

    With `lockstep`, times are message stamps and each step is computed from
    the joint states of its own stamp (the period end it answers), waiting
    for them as long as it takes; nothing goes stale, since the world waits
    for the command, and a step more than `stale_after_s` after the last
    command (an episode reset: the clock jumps over the reset gap) restarts
    from the measured joints. So the commands do not depend on the order in
    which the joint states, the clock and the step happen to be delivered,
    and a lockstep run is repeatable.
    """

    def __init__(
        self,
        stepper: CartesianStepper,
        actions: np.ndarray,
        stale_after_s: float,
        resync_tolerance: float,
        delta_tolerance: float,
        lockstep: bool = False,
    ) -> None:
        self.stepper = stepper
        self.lockstep = lockstep
        self.actions = np.asarray(actions, dtype=float).reshape(-1, 3)
        self.stale_after_s = stale_after_s
        self.resync_tolerance = resync_tolerance
        self.delta_tolerance = delta_tolerance
        self._q: np.ndarray | None = None
        self._q_time = -np.inf
        self._command_time = -np.inf
        self._waiting: tuple[np.ndarray, float] | None = None
        self._synced = False
        self.holding = True
        self.hold_reason = "no step command yet"
        self.resyncs = 0
        self.dropped_stale = 0

    def joint_state(self, q: np.ndarray, t: float) -> StepResult | None:
        """Take a measurement; the command of a step that was waiting for it, if any."""
        self._q = np.asarray(q, dtype=float).copy()
        self._q_time = t
        if self._waiting is None:
            return None
        delta, since = self._waiting
        if self.lockstep:
            if t < since - STAMP_TOLERANCE_S:
                return None  # an older period's joint states: keep waiting for the step's own
            self._waiting = None
            return self._command(delta, t)
        self._waiting = None
        if abs(t - since) > self.stale_after_s:
            self.dropped_stale += 1
            return None
        return self._command(delta, t)

    def state_fresh(self, t: float) -> bool:
        """Joint states at most stale_after_s old (a clock that jumped back: not fresh);
        in lockstep, joint states of stamp t or newer."""
        if self._q is None:
            return False
        if self.lockstep:
            return self._q_time >= t - STAMP_TOLERANCE_S
        return abs(t - self._q_time) <= self.stale_after_s

    def step(self, action: int, delta: np.ndarray, t: float) -> StepResult | None:
        """The joint command for one step; None while it waits for fresh joint states.

        RejectedStep (and nothing moves) for an action outside the set or a
        delta that is not finite or not the action's.
        """
        if not 0 <= action < len(self.actions):
            raise RejectedStep(
                "bad_action", f"action {action} is outside the task's {len(self.actions)} actions"
            )
        delta = np.asarray(delta, dtype=float)
        if not np.all(np.isfinite(delta)):
            raise RejectedStep("bad_delta", f"delta {delta.tolist()} is not finite")
        if np.max(np.abs(delta - self.actions[action])) > self.delta_tolerance:
            raise RejectedStep(
                "bad_delta",
                f"delta {delta.tolist()} is not action {action}'s {self.actions[action].tolist()}",
            )
        if not self.state_fresh(t):
            if self._waiting is not None:
                self.dropped_stale += 1  # superseded by this newer step
            self._waiting = (delta, t)
            if not self.lockstep:  # in lockstep its joint states are merely still on the way
                self._hold("joint_states stale")
            return None
        return self._command(delta, t)

    def watchdog(self, t: float) -> str | None:
        """Check the streams at time t; the reason if the controller just started holding.
        Nothing to check in lockstep: the world waits for the next command."""
        if self.lockstep:
            return None
        if self._waiting is not None and abs(t - self._waiting[1]) > self.stale_after_s:
            self._waiting = None
            self.dropped_stale += 1
        if self.holding:
            return None
        if not self.state_fresh(t):
            return self._hold("joint_states stale")
        if abs(t - self._command_time) > self.stale_after_s:  # abs: a sim clock reset
            return self._hold("no step command")
        return None

    def _command(self, delta: np.ndarray, t: float) -> StepResult:
        if self.lockstep and t - self._command_time > self.stale_after_s:
            self._synced = False  # a new episode: the clock jumped over the simulator's reset
        if not self._synced or np.max(np.abs(self._q - self.stepper.q)) > self.resync_tolerance:
            self.stepper.reset(self._q)
            self.resyncs += 1
        self._synced = True
        self._command_time = t
        self.holding, self.hold_reason = False, ""
        return self.stepper.step(delta)

    def _hold(self, reason: str) -> str | None:
        """Hold (restart from the measured joints later); the reason if this is a new hold."""
        self._synced = False
        if self.holding and self.hold_reason == reason:
            return None
        self.holding, self.hold_reason = True, reason
        return reason


def quaternion(rotation: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rotation, dtype=float)
    trace = float(np.trace(m))
    if trace > 0.0:
        s = 2.0 * np.sqrt(trace + 1.0)
        q = (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, s / 4
    else:
        i = int(np.argmax(np.diag(m)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
        v = np.empty(3)
        v[i] = s / 4.0
        v[j] = (m[j, i] + m[i, j]) / s
        v[k] = (m[k, i] + m[i, k]) / s
        q = (*v, (m[k, j] - m[j, k]) / s)
    return tuple(float(c) for c in q)


def task_geometry(task: str, variant: str) -> tuple[Workspace, np.ndarray]:
    """The task's workspace and action set, from its one definition (a taspl_core.robot.task_registry plugin)."""
    t = make_task(task, variant)
    return t.workspace, np.asarray(t.actions, dtype=float)


def _defaults(name: str) -> dict[str, Any]:
    """config/<name>.yaml's parameters: the one place the defaults live."""
    path = Path(get_package_share_directory("taspl_core")) / "config" / f"{name}.yaml"
    with path.open() as f:
        return yaml.safe_load(f)[name]["ros__parameters"]


class CartesianController(Node):
    """ROS wiring around StepGate (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("cartesian_controller")
        defaults = _defaults("cartesian_controller")
        p = {
            name: self.declare_parameter(
                name, defaults[name], ParameterDescriptor(description=text)
            ).value
            for name, text in PARAMETERS.items()
        }
        self.joint_names = list(p["joint_names"])
        period = 1.0 / p["control_rate"]
        workspace, actions = task_geometry(p["task"], p["variant"])
        stepper = CartesianStepper(workspace, period, speed_scale=p["speed_scale"])
        self.gate = StepGate(
            stepper,
            actions,
            stale_after_s=p["stale_periods"] * period,
            resync_tolerance=p["resync_tolerance_rad"],
            delta_tolerance=p["delta_tolerance_m"],
            lockstep=p["lockstep"],
        )
        self.frame_id = p["frame_id"]
        self.counters = dict.fromkeys(
            (
                "commands",
                "clamped",
                "joint_states",
                "bad_action",
                "bad_delta",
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
        joint_qos = LATCHED if p["lockstep"] else qos_profile_sensor_data
        self._lockstep = p["lockstep"]
        self.create_subscription(
            JointState,
            p["joint_states_topic"],
            self._on_joint_state,
            joint_qos,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible),
        )
        self.create_subscription(StepCommand, p["step_topic"], self._on_step, RELIABLE)
        # Wall-clock timer: the status keeps coming while a lockstep simulator's clock waits.
        self.create_timer(
            p["status_period_s"], self._on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        self.get_logger().info(
            f"cartesian controller for {p['task']} ({p['variant']}): {len(actions)} actions, "
            f"workspace {np.round(workspace.lower, 3).tolist()}.."
            f"{np.round(workspace.upper, 3).tolist()}; {p['step_topic']} -> "
            f"{p['command_topic']}"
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
        o.x, o.y, o.z, o.w = quaternion(rotation)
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
    return spin_node(CartesianController, "cartesian_controller", __doc__, args)


if __name__ == "__main__":
    sys.exit(main())
