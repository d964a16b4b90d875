"""The safety gate of the Cartesian controller, without ROS: validation, staleness, holds and
resynchronisation around a CartesianStepper, unit-tested apart from the node."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.method.settings import setting
from taspl_core.robot.cartesian import CartesianStepper, StepResult, Workspace
from taspl_core.robot.steps import StepBox, step_error
from taspl_core.robot.task_registry import make_task


@dataclass(frozen=True, kw_only=True)
class ControllerSettings:
    """The cartesian_controller's parameters, each with its default and why."""

    task: str = setting("car_balance", "task whose workspace and action set apply (a plugin)")
    variant: str = setting("nominal", "task variant (its workspace can differ: pivot_moved)")
    lockstep: bool = setting(
        True,
        "read /joint_states reliable + transient-local as the lockstep sim sends them "
        "(false: sensor-data QoS, for real-time sims and real drivers)",
    )
    joint_names: tuple[str, ...] = setting(
        tuple(f"lbr_A{i}" for i in range(1, 8)),
        "the arm's joints, in command order, as /joint_states names them",
    )
    control_rate: float = setting(
        20.0, "steps per second (Hz): a command moves a joint at most its limit / control_rate"
    )
    robot_model: str = setting(
        "iiwa7", "the arm: iiwa7 or iiwa14 (its kinematics and limits; the simulator is an iiwa7)"
    )
    speed_scale: float = setting(1.0, "fraction of the joint speed limits a command may use")
    min_step_interval: float = setting(
        0.8,
        "periods: a step sooner than this after the last command is refused (too_soon), so "
        "a burst after a stall runs at about the control rate",
    )
    stale_periods: float = setting(
        3.0, "joint states or step commands older than this many periods: hold"
    )
    resync_tolerance_rad: float = setting(
        0.05, "measured joints this far from the last command: restart from them"
    )
    delta_tolerance_m: float = setting(
        1e-6, "a step's delta may differ from its action's (or leave the continuous steps) by this"
    )
    step_topic: str = setting("/taspl/step", "StepCommand input")
    trusted_publishers: tuple[str, ...] = setting(
        ("learner",),
        "nodes whose steps move the arm ('*': any); while another publishes, all are refused",
    )
    joint_states_topic: str = setting(
        "/joint_states", "JointState input (/lbr/joint_states for lbr_fri_ros2_stack)"
    )
    command_topic: str = setting(
        "/forward_position_controller/commands", "Float64MultiArray joint position output"
    )
    target_topic: str = setting(
        "/cartesian_motion_controller/target_frame", "PoseStamped target output ('' for none)"
    )
    frame_id: str = setting("world", "frame of the workspace and of the target pose")
    status_period_s: float = setting(
        0.5, "period of the watchdog check and of the DiagnosticArray on /diagnostics"
    )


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
        steps: StepBox,
        stale_after_s: float,
        resync_tolerance: float,
        delta_tolerance: float,
        lockstep: bool = False,
        min_interval_s: float = 0.0,
    ) -> None:
        """`min_interval_s`: in real time, the least time between two commands (a step
        sooner is refused), and each command's joint budget is the share of a period since
        the last one; in lockstep the world advances one period per command."""
        self.stepper = stepper
        self.min_interval_s = min_interval_s
        self.lockstep = lockstep
        self.actions = np.asarray(actions, dtype=float).reshape(-1, 3)
        self.steps = steps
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
        delta that is not finite, not the action's, or (CONTINUOUS_ACTION) not
        one of the task's continuous steps.
        """
        delta = np.asarray(delta, dtype=float)
        if refusal := step_error(self.actions, self.steps, action, delta, self.delta_tolerance):
            raise RejectedStep(*refusal)
        since = t - self._command_time
        if not self.lockstep and (since == 0.0 or 0.0 <= since < self.min_interval_s):
            raise RejectedStep(
                "too_soon",
                f"step {1e3 * since:.0f} ms after the last command "
                f"(at least {1e3 * self.min_interval_s:.0f} ms)",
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
        # In lockstep the world advances one period per command: a full budget each.
        elapsed = None if self.lockstep or t < self._command_time else t - self._command_time
        self._command_time = t
        self.holding, self.hold_reason = False, ""
        return self.stepper.step(delta, elapsed)

    def _hold(self, reason: str) -> str | None:
        """Hold (restart from the measured joints later); the reason if this is a new hold."""
        self._synced = False
        if self.holding and self.hold_reason == reason:
            return None
        self.holding, self.hold_reason = True, reason
        return reason


def task_geometry(task: str, variant: str) -> tuple[Workspace, np.ndarray, StepBox]:
    """The task's workspace, discrete steps and continuous ones, from its one definition (a
    taspl_core.tasks plugin)."""
    t = make_task(task, variant)
    return t.workspace, np.asarray(t.actions, dtype=float), t.steps
