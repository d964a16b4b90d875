"""Task names and variants -> task objects: the one place the sim node, the env and bench look up."""

from __future__ import annotations

from typing import Any

from taspl_sim.tasks import car_balance, object_pulling
from taspl_sim.tasks.base import RobotTask

TASKS: dict[str, type[RobotTask]] = {
    car_balance.NAME: car_balance.CarBalanceTask,
    object_pulling.NAME: object_pulling.ObjectPullingTask,
}

VARIANTS: dict[str, tuple[str, ...]] = {
    car_balance.NAME: tuple(car_balance.VARIANTS),
    object_pulling.NAME: tuple(object_pulling.VARIANTS),
}


def make_task(name: str, variant: str = "nominal", **kwargs: Any) -> RobotTask:
    """The task `name` in `variant`; ValueError names the valid choices."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; choose from {sorted(TASKS)}")
    return TASKS[name](variant=variant, **kwargs)
