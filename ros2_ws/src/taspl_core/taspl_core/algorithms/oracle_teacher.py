"""A simulated teacher that watches the task state as a person would, without ROS.

A person teaching in the task space looks at the observed dims o and knows
roughly where they should head; they press "more" or "less" on a dim when it
is clearly off, not on every tick, and less and less often as the policy
improves. The oracle does the same:

1. the task's *expert* turns the state into a signed difference per observed
   dim, desired o minus o (`RobotTask.expert_difference` of taspl_sim: the
   car towards the centre at a speed proportional to its distance; the puck
   towards a point a little further along the reference path);
2. with probability ``p0 * exp(-beta * t)`` (t = states answered so far;
   BD-COACH's decaying attention) the teacher gives feedback at all - one
   random draw per state, always, so the seed fixes the whole sequence;
3. where it does, ``h_i = sign(difference_i)`` on dims with
   ``|difference_i| > dead_band_i`` and 0 elsewhere.

It follows `taspl_core.algorithms.teachers.StateSpaceTeacher` (the same decaying
attention, p0 and beta by default, and a per-dim dead band, here a fraction of
e_o), computed from the state stream alone: the library teacher compares next
states under the expert's and the agent's actions, which needs the agent's
action and a copy of the simulator - more than a person, or a node on the ROS
graph, has. The oracle node of taspl_teleop and `bench` on the robot tasks
(taspl_sim.tasks.bench_tasks) both use it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

Expert = Callable[[np.ndarray], np.ndarray]
"""s -> desired o minus o, one entry per observed dim (the task's expert_difference)."""


class BadState(ValueError):
    """A state the teacher cannot judge (NaN/inf, wrong size, unexpected dims)."""


class SimulatedTeacher:
    """Dead band, decaying feedback probability and a seeded draw (module docstring)."""

    def __init__(
        self, expert: Expert, dead_band: Sequence[float], p0: float, beta: float, seed: int
    ) -> None:
        if not 0.0 <= p0 <= 1.0:
            raise ValueError(f"p0 {p0} must be a probability")
        if beta < 0.0:
            raise ValueError("beta must be >= 0")
        if not dead_band or any(b < 0.0 for b in dead_band):
            raise ValueError(f"dead_band {list(dead_band)} must be one or more values >= 0")
        self.expert = expert
        self.dead_band = np.asarray(dead_band, dtype=float)
        self.p0 = p0
        self.beta = beta
        self.rng = np.random.default_rng(seed)
        self.t = 0
        self.corrections = 0

    def probability(self) -> float:
        """The chance of feedback on the next state."""
        return self.p0 * math.exp(-self.beta * self.t)

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """h (int8, one per dead-band entry; all zeros when silent) for the state s.

        Every call advances the teacher's clock and draws once, a bad state
        included (BadState is raised after the draw), so the answers depend
        only on the seed and the states.
        """
        attentive = self.rng.random() < self.probability()
        self.t += 1
        s = np.asarray(s, dtype=float)
        if not np.all(np.isfinite(s)):
            raise BadState(f"state {s.tolist()} is not finite")
        diff = np.asarray(self.expert(s), dtype=float)
        if diff.shape != self.dead_band.shape or not np.all(np.isfinite(diff)):
            raise BadState(
                f"the expert gave {diff.tolist()} for {self.dead_band.size} observed dims"
            )
        if not attentive:
            return np.zeros(diff.size, dtype=np.int8)
        h = (np.sign(diff) * (np.abs(diff) > self.dead_band)).astype(np.int8)
        if h.any():
            self.corrections += 1
        return h
