"""Shared helpers for the robot-world tests."""

from __future__ import annotations

import numpy as np

from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld


def world(task: str, variant: str = "nominal", **kwargs: float) -> TaskWorld:
    return TaskWorld(make_task(task, variant, **kwargs))


def hold(w: TaskWorld, ticks: int) -> np.ndarray:
    """Keep the tool where it is for `ticks` control periods."""
    still = int(np.argmin(np.linalg.norm(w.task.actions, axis=1)))
    s = w.state()
    for _ in range(ticks):
        s = w.step_action(still)
    return s
