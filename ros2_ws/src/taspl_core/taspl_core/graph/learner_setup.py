"""The agent the learner node would build, outside the graph: retraining, offline teaching
and the benchmarks of the graph learn with exactly the learner's settings."""

from __future__ import annotations

from typing import Any

from taspl_core.graph.node_params import learner_parameters
from taspl_core.method.agent import PilotingAgent
from taspl_core.method.learner_session import agent_from_parameters
from taspl_core.method.settings import AgentConfig, from_flat
from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot.steps import task_spec
from taspl_core.robot.task_registry import RobotTaskDefinition, make_task


def learner_spec(task: RobotTaskDefinition, params: dict[str, Any]) -> TaskSpec:
    """The task's spec in the action space the learner's IIDM searches: its discrete steps,
    or with `iidm: cem` its continuous ones (robot.steps)."""
    return task_spec(task, from_flat(AgentConfig(), params).continuous_actions)


def learner_agent(
    task_name: str,
    variant: str = "nominal",
    seed: int = 0,
    overrides: dict | None = None,
    mode: str = "teach",
) -> tuple[PilotingAgent, RobotTaskDefinition]:
    """The agent the learner node would build for `task_name` from its YAML (plus
    `overrides`), and the task: retraining and offline teaching learn as the robot does."""
    task = make_task(task_name, variant)
    p = learner_parameters(task_name) | (overrides or {})
    return agent_from_parameters(learner_spec(task, p), p, seed, mode), task
