"""A robot task's end-effector steps: its discrete set, or a continuous box (`iidm: cem`).

The discrete steps are `task.actions`, one (3,) displacement per index. The
continuous ones are `task.steps`, a `StepBox`: an action a in [-1, 1]^d is a
displacement along the task's d axes, so the CEM IIDM searches the same
space on the car (a z step in a range) and the puck (an XY step in a disc).
A StepCommand says which with its `action`: an index, or `CONTINUOUS_ACTION`
with the displacement in `delta`; the controller checks either against the
task (`StepBox.error`), so no publisher can ask for a longer step.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from taspl_core.method.task_spec import TaskSpec

if TYPE_CHECKING:
    from taspl_core.robot.task_registry import RobotTaskDefinition

CONTINUOUS_ACTION = 2**32 - 1
"""StepCommand's `action` for a continuous step (its constant CONTINUOUS; the largest uint32,
never an index)."""


@dataclass(frozen=True)
class StepBox:
    """Continuous tool steps: a in [-1, 1]^d is `scale * a @ axes` (m, world), or with `disc`
    (d = 2) the box mapped one-to-one onto the unit disc first."""

    axes: tuple[tuple[float, float, float], ...]
    """One unit direction (world) per action value; orthonormal."""
    scale: float
    """m per unit of action: the longest step of the task's discrete set, so both reach as far."""
    disc: bool = False
    """A planar step that reaches as far in every direction: the square is mapped onto the disc
    by the elliptical grid map (one-to-one and smooth, so f learns one action per step; a clip
    would send every corner to the same rim)."""

    def __post_init__(self) -> None:
        axes = np.asarray(self.axes, dtype=float)
        if (
            axes.ndim != 2
            or axes.shape[1] != 3
            or not np.allclose(axes @ axes.T, np.eye(len(axes)))
        ):
            raise ValueError(f"StepBox axes must be orthonormal 3-vectors, not {self.axes}")
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(f"StepBox scale must be a positive length, not {self.scale}")
        if self.disc and len(axes) != 2:
            raise ValueError("a StepBox disc has two axes")

    @property
    def dim(self) -> int:
        return len(self.axes)

    def delta(self, a: np.ndarray) -> np.ndarray:
        """(..., d) actions -> (..., 3) displacements, m."""
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        if self.disc:
            x, y = a[..., 0], a[..., 1]
            a = np.stack([x * np.sqrt(1.0 - y * y / 2.0), y * np.sqrt(1.0 - x * x / 2.0)], -1)
        return self.scale * a @ np.asarray(self.axes, dtype=float)

    def action(self, delta: np.ndarray) -> np.ndarray:
        """(..., 3) displacements -> (..., d) actions: the inverse of `delta` on its steps."""
        a = np.asarray(delta, dtype=float) @ np.asarray(self.axes, dtype=float).T / self.scale
        if not self.disc:
            return a
        a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1.0)  # a hair past the rim
        u, v = a[..., 0], a[..., 1]
        r = 2.0 * np.sqrt(2.0)
        s, t = 2.0 + u * u - v * v, 2.0 - u * u + v * v
        x = 0.5 * (np.sqrt(np.maximum(s + r * u, 0.0)) - np.sqrt(np.maximum(s - r * u, 0.0)))
        y = 0.5 * (np.sqrt(np.maximum(t + r * v, 0.0)) - np.sqrt(np.maximum(t - r * v, 0.0)))
        return np.clip(np.stack([x, y], -1), -1.0, 1.0)

    def error(self, delta: np.ndarray, tolerance: float) -> str:
        """Why `delta` is no step of this box ('' if it is, to within `tolerance` m): a
        component off its axes, or a step past `scale` (per axis; in a disc, its length)."""
        axes = np.asarray(self.axes, dtype=float)
        delta = np.asarray(delta, dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):  # a huge delta: inf, refused below
            along = delta @ axes.T
            off = np.max(np.abs(delta - along @ axes))
            reach = np.linalg.norm(along) if self.disc else np.max(np.abs(along))
        if off <= tolerance and reach <= self.scale + tolerance:
            return ""
        return (
            f"delta {np.array2string(delta, precision=6)} is no continuous step of this task: "
            f"{reach:.6g} m against at most {self.scale} m {self.where}, {off:.3g} m off them"
        )

    @property
    def where(self) -> str:
        """What the steps are, in words: their length's limit and their axes."""
        kind = "in a disc over" if self.disc else "along each of"
        return f"{kind} {[list(a) for a in self.axes]}"


def task_spec(task: RobotTaskDefinition, continuous: bool) -> TaskSpec:
    """The task's spec over its discrete steps, or over its StepBox (`continuous`)."""
    return task.spec.with_continuous_actions(task.steps.dim) if continuous else task.spec


def step_deltas(task: RobotTaskDefinition, a: np.ndarray, continuous: bool) -> np.ndarray:
    """(B, 3) displacements of B actions: indices (B,), or box actions (B, d)."""
    if continuous:
        return task.steps.delta(np.reshape(a, (-1, task.steps.dim)))
    return np.asarray(task.actions, dtype=float)[np.asarray(a, dtype=int).reshape(-1)]


def step_command(
    task: RobotTaskDefinition, action: int | np.ndarray, continuous: bool
) -> tuple[int, np.ndarray]:
    """StepCommand's (action, delta) for what the agent chose: an index and its step, or
    (`continuous`) CONTINUOUS_ACTION and the box action's step."""
    delta = step_deltas(task, action, continuous)[0]
    return (CONTINUOUS_ACTION if continuous else int(action)), delta


def step_error(
    actions: np.ndarray, steps: StepBox, action: int, delta: np.ndarray, tolerance: float
) -> tuple[str, str] | None:
    """Why StepCommand's (action, delta) is no step of the task: (counter, message), or None.
    An index must be one of `actions` with its delta to within `tolerance` m; a
    CONTINUOUS_ACTION's delta one of `steps`."""
    if action != CONTINUOUS_ACTION and not 0 <= action < len(actions):
        return "bad_action", f"action {action} is outside the task's {len(actions)} actions"
    if not np.all(np.isfinite(delta)):
        return "bad_delta", f"delta {delta.tolist()} is not finite"
    if action == CONTINUOUS_ACTION:
        error = steps.error(delta, tolerance)
        return ("bad_delta", error) if error else None
    if np.max(np.abs(delta - actions[action])) > tolerance:
        return (
            "bad_delta",
            f"delta {delta.tolist()} is not the task's action {action}, {actions[action].tolist()}",
        )
    return None


def checked_action(
    task: RobotTaskDefinition, continuous: bool, tolerance: float
) -> Callable[[int, np.ndarray], int | np.ndarray]:
    """A recorded step (StepCommand's action and delta) -> the agent's action: its index, or
    (`continuous`) its delta's box action. ValueError for a step that is none of the task's,
    to within `tolerance` m (a bag of another task, or continuous steps for a discrete f)."""
    actions = np.asarray(task.actions, dtype=float)

    def action(index: int, delta: np.ndarray) -> int | np.ndarray:
        delta = np.asarray(delta, dtype=float)
        if continuous:
            if error := task.steps.error(delta, tolerance):
                raise ValueError(error)
            return task.steps.action(delta)
        if index == CONTINUOUS_ACTION:
            raise ValueError(
                "continuous steps (a learner with iidm cem): retrain f with --iidm cem, "
                "or pi_o alone with --which policy"
            )
        if refusal := step_error(actions, task.steps, index, delta, tolerance):
            raise ValueError(f"{refusal[1]} (a bag of another task?)")
        return int(index)

    return action
