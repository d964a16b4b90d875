"""Evaluation as in the thesis: the return of the current policy, without feedback,
at regular points of training, and the learning curve those points make."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from taspl_core.envs.gym_tasks import TaskEnv
from taspl_core.method.iidm import Action

Act = Callable[[np.ndarray], Action]


@dataclass(frozen=True)
class Score:
    """One evaluation point: the mean return and, for a task that has one, the mean of its
    own episode measure (the puck's Hausdorff distance to the reference path, m)."""

    ret: float
    metric: float = float("nan")


def evaluate(env: TaskEnv, act: Act, episodes: int, seeds: list[int]) -> Score:
    """Mean undiscounted return (and episode metric) of `act` over `episodes` episodes
    started from `seeds`."""
    total, metrics = 0.0, []
    for k in range(episodes):
        s = env.reset(seed=seeds[k % len(seeds)])
        done = False
        while not done:
            s, r, terminated, truncated = env.step(act(s))
            total += r
            done = terminated or truncated
        metrics.append(env.episode_metric)
    return Score(total / episodes, float(np.mean(metrics)))


@dataclass
class Curve:
    """Learning curve: evaluation return and feedback rate at each evaluation step."""

    steps: list[int] = field(default_factory=list)
    returns: list[float] = field(default_factory=list)
    feedback_rate: list[float] = field(default_factory=list)
    corrections: list[int] = field(default_factory=list)
    metrics: list[float] = field(default_factory=list)

    def add(self, step: int, score: Score, rate: float, corrections: int) -> None:
        self.steps.append(step)
        self.returns.append(score.ret)
        self.metrics.append(score.metric)
        self.feedback_rate.append(rate)
        self.corrections.append(corrections)

    def steps_to(self, target: float) -> int | None:
        """First evaluated step whose return reaches `target` (None if never)."""
        for step, ret in zip(self.steps, self.returns, strict=True):
            if ret >= target - 1e-9:
                return step
        return None

    def steps_to_metric(self, target: float) -> int | None:
        """First evaluated step whose episode metric is at or below `target` (None if never)."""
        for step, metric in zip(self.steps, self.metrics, strict=True):
            if metric <= target + 1e-9:
                return step
        return None

    def final(self) -> float:
        return self.returns[-1] if self.returns else float("nan")

    def final_metric(self) -> float:
        return self.metrics[-1] if self.metrics else float("nan")

    def as_dict(self) -> dict[str, list]:
        return {
            "steps": self.steps,
            "returns": self.returns,
            "feedback_rate": self.feedback_rate,
            "corrections": self.corrections,
            **({"metrics": self.metrics} if np.isfinite(self.metrics).any() else {}),
        }


def eval_seeds(run_seed: int, episodes: int) -> list[int]:
    """The same start states at every evaluation of a run, distinct across runs."""
    return [100_000 + 1000 * run_seed + k for k in range(episodes)]
