"""Episode bookkeeping of a live learner: return, feedback rate, end, log.

Kept apart from the node so the same accounting serves the learner, the
retraining from bags and the demo report, and is tested without ROS.
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np


@dataclass
class EpisodeRecord:
    episode: int
    mode: str
    steps: int
    episode_return: float
    corrections: int
    feedback_rate: float
    success: bool
    metric: float


@dataclass
class Episode:
    """One running episode: `observe` each state reached, `act` on each step taken."""

    number: int
    mode: str
    max_steps: int
    reward: Callable[[np.ndarray], float]
    success: Callable[[np.ndarray], bool]
    metric: Callable[[np.ndarray], float] | None = None
    steps: int = 0
    episode_return: float = 0.0
    corrections: int = 0
    reached: bool = False
    observations: list[np.ndarray] = field(default_factory=list)

    def observe(self, s: np.ndarray) -> bool:
        """Record the state reached; True when the episode ends there (goal or time)."""
        self.observations.append(np.asarray(s, dtype=float))
        self.reached = self.success(s)
        return self.reached or self.steps >= self.max_steps

    def act(self, s: np.ndarray, corrected: bool) -> None:
        """Count one control step taken from `s`, with its reward."""
        self.steps += 1
        self.corrections += int(corrected)
        self.episode_return += self.reward(s)

    @property
    def feedback_rate(self) -> float:
        return self.corrections / self.steps if self.steps else 0.0

    def record(self) -> EpisodeRecord:
        metric = float("nan")
        if self.metric is not None and self.observations:
            metric = self.metric(np.stack(self.observations))
        return EpisodeRecord(
            self.number,
            self.mode,
            self.steps,
            self.episode_return,
            self.corrections,
            self.feedback_rate,
            self.reached,
            metric,
        )


class EpisodeLog:
    """episodes.csv: one row per finished episode, appended and flushed at once."""

    FIELDS: ClassVar[list[str]] = list(EpisodeRecord.__dataclass_fields__)

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        if not self.path.exists() or self.path.stat().st_size == 0:
            with self.path.open("w", newline="") as f:
                csv.DictWriter(f, self.FIELDS).writeheader()

    def append(self, record: EpisodeRecord) -> None:
        with self.path.open("a", newline="") as f:
            csv.DictWriter(f, self.FIELDS).writerow(asdict(record))

    @staticmethod
    def read(path: Path) -> list[dict[str, str]]:
        with Path(path).open(newline="") as f:
            return list(csv.DictReader(f))
