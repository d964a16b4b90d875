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
    """Continuous tool steps: a in [-1, 1]^d is `scale * a @ axes` (m, world)."""

    axes: tuple[tuple[float, float, float], ...]
    """One unit direction (world) per action value."""
    scale: float
    """m per unit of action: the longest step of the task's discrete set, so both reach as far."""
    disc: bool = False
    """Clip a to the unit ball, so a planar step reaches as far in every direction (the box's
    corners would be sqrt(2) longer diagonally)."""

    @property
    def dim(self) -> int:
        return len(self.axes)

    def delta(self, a: np.ndarray) -> np.ndarray:
        """(..., d) actions -> (..., 3) displacements, m."""
        a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
        if self.disc:
            a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1.0)
        return self.scale * a @ np.asarray(self.axes, dtype=float)

    def action(self, delta: np.ndarray) -> np.ndarray:
        """(..., 3) displacements -> (..., d) actions: the inverse of `delta` on its steps."""
        return np.asarray(delta, dtype=float) @ np.asarray(self.axes, dtype=float).T / self.scale

    def error(self, delta: np.ndarray, tolerance: float) -> str:
        """Why `delta` is no step of this box ('' if it is, to within `tolerance` m)."""
        nearest = self.delta(self.action(delta))
        if np.max(np.abs(nearest - delta)) <= tolerance:
            return ""
        where = "in a disc" if self.disc else "along its axes"
        return (
            f"delta {np.round(delta, 6).tolist()} is no continuous step of this task "
            f"(at most {self.scale} m {where} {list(self.axes)}; nearest {nearest.round(6).tolist()})"
        )


def task_spec(task: RobotTaskDefinition, continuous: bool) -> TaskSpec:
    """The task's spec over its discrete steps, or over its StepBox (`continuous`)."""
    return task.spec.with_continuous_actions(task.steps.dim) if continuous else task.spec


def step_deltas(task: RobotTaskDefinition, a: np.ndarray, continuous: bool) -> np.ndarray:
    """(B, 3) displacements of B actions: indices (B,), or box actions (B, d)."""
    if continuous:
        return task.steps.delta(np.reshape(a, (-1, task.steps.dim)))
    return np.asarray(task.actions, dtype=float)[np.asarray(a, dtype=int).reshape(-1)]


def step_command(task: RobotTaskDefinition, action: int | np.ndarray) -> tuple[int, np.ndarray]:
    """StepCommand's (action, delta) for what the agent chose: an index and its step, or
    CONTINUOUS_ACTION and the box action's step."""
    if np.ndim(action) == 0:
        return int(action), np.asarray(task.actions[int(action)], dtype=float)
    return CONTINUOUS_ACTION, task.steps.delta(action)
