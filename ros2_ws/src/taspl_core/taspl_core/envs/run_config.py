"""What a benchmark run needs beyond the agent's settings: run lengths, targets, the teacher.

`EnvDefaults` extends the agent's own `AgentConfig` (method.settings), so a
learning setting is defined once and `bench` reads the same field the learner
node declares as a ROS parameter. Each task carries its EnvDefaults
(envs.gym_tasks: thesis Table 5-1 for the classics; the robot tasks read the
learner's YAML).
"""

from __future__ import annotations

from dataclasses import dataclass

from taspl_core.method.settings import AgentConfig, setting


@dataclass(frozen=True)
class TeacherConfig:
    """The simulated state-space teacher (peers: BD-COACH p0 * exp(-beta t), dead band)."""

    p0: float = setting(0.8, "probability of correcting at the start")
    beta: float = setting(5e-4, "decay per step of that probability")
    dead_band: float = setting(
        1.0,
        "larger, fewer corrections: a scale on GymTask.dead_band for the classics; "
        "the oracle's band as a fraction of e_o for the robot tasks",
    )
    action_grid: int = setting(
        21, "a continuous action: levels per value among which it finds the motion it wants"
    )


@dataclass(frozen=True, kw_only=True)
class EnvDefaults(AgentConfig):
    """A task's benchmark settings: the agent's (Table 5-1) plus run lengths and targets."""

    teach_steps: int = setting(1000, "environment steps of teaching in the original task")
    reuse_steps: int = setting(500, "environment steps of reuse in each changed task")
    eval_every: int = setting(50, "steps between evaluations of the learning curve")
    eval_episodes: int = setting(3, "episodes per evaluation point")
    target_return: float = setting(0.0, "Table I's return for the original task")
    variant_targets: dict[str, float] = setting({}, "Table I's return per variant")
    demo_steps: int = setting(
        2000, "offline algorithms: noisy-expert steps recorded as state-only demonstrations"
    )
    offline_updates: int = setting(
        3000, "offline algorithms: gradient steps fitting pi_o (or BCO's clone) on them"
    )
    teacher: TeacherConfig = setting(TeacherConfig(), "the simulated teacher")
    metric: str = setting("", "the task's own measure beside the return ('' none; hausdorff)")
    target_metric: float = setting(float("nan"), "the target of `metric` (lower is better)")

    def target(self, variant: str) -> float:
        """The Table I return for `variant` (the original's for a custom change)."""
        return self.variant_targets.get(variant, self.target_return)
