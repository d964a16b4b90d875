"""Robot tasks as plugins, found through the entry-point group `taspl_core.tasks`.

The learner and the cartesian_controller live here in taspl_core, the task
definitions (MuJoCo scenes, state estimation from mocap, experts) in
taspl_sim, which itself builds on taspl_core's kinematics. A package
dependency from taspl_core back to taspl_sim would be a cycle colcon refuses,
so taspl_sim registers its tasks instead:

    entry_points={"taspl_core.tasks": ["car_balance = taspl_sim.tasks.car_balance:CarBalanceTask"]}

and any other package can add its own task the same way, without touching
this one.
"""

from __future__ import annotations

from importlib.metadata import EntryPoint, entry_points
from typing import Any, Protocol

import numpy as np

from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot import Workspace
from taspl_core.robot.steps import StepBox

GROUP = "taspl_core.tasks"


class RobotTaskDefinition(Protocol):
    """What the nodes of taspl_core use of a task (taspl_sim's RobotTask provides it)."""

    name: str
    variant: str
    spec: TaskSpec
    actions: np.ndarray
    """(num_actions, 3): the end-effector displacement (m, world) of each action."""
    steps: StepBox
    """The continuous steps in place of `actions`, for the CEM IIDM (robot.steps)."""
    workspace: Workspace
    episode_seconds: float
    control_rate: float
    """Hz: the graph's default control rate for this task."""

    def reward(self, s: np.ndarray) -> float: ...

    def success(self, s: np.ndarray) -> bool: ...


def task_entry_points() -> dict[str, EntryPoint]:
    return {ep.name: ep for ep in entry_points(group=GROUP)}


def task_names() -> list[str]:
    return sorted(task_entry_points())


def make_task(name: str, variant: str = "nominal", **kwargs: Any) -> RobotTaskDefinition:
    """The task `name` in `variant`; ValueError lists the installed tasks."""
    found = task_entry_points()
    if name not in found:
        installed = ", ".join(sorted(found)) or f"none (no package registers {GROUP})"
        raise ValueError(f"unknown task {name!r}; installed: {installed}")
    return found[name].load()(variant=variant, **kwargs)
