"""What the learning algorithms need to know about a task, and nothing more.

Every environment the library learns in (the Gymnasium classics, the MuJoCo
robot tasks, the live ROS graph) describes itself with one `TaskSpec`, so the
same PILOTING / TIPS code runs in all of them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

NullPrior = Callable[[np.ndarray], np.ndarray]
"""n(s): the desired value of the unobserved dims u given the full state s."""
SteerPrior = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""n(s, o_des): the unobserved dims that the desired observation o_des needs."""


@dataclass(frozen=True)
class TaskSpec:
    """The task as the thesis defines it (chapter 4 and Table 5-1).

    `observed` indexes the task-space dims o inside the full state s; the
    remaining dims are u, whose target in the IIDM comes from `null_prior`.
    `weights` has one entry per dim of s: the diagonal of w in
    argmin_a || w * ([o_des, n(s)] - f(s, a)) ||.
    The actions are either `num_actions` discrete ones, indexed, or (`action_dim` > 0,
    `num_actions` 0) a continuous box [-1, 1]^action_dim that the env scales to its own.
    """

    name: str
    state_names: tuple[str, ...]
    observed: tuple[int, ...]
    num_actions: int
    e_o: tuple[float, ...]
    weights: tuple[float, ...]
    null_prior: NullPrior | None = None
    action_values: tuple[tuple[float, ...], ...] = field(default_factory=tuple)
    angular: tuple[int, ...] = ()
    """Dims that are angles wrapped to (-pi, pi] (the puck's bearing phi)."""
    steer_prior: SteerPrior | None = None
    """Optional n(s, o_des), for the IIDM's `null_target: steer` (the puck: the string taut and
    turned the way pi_o wants the puck to go; a task with no such knowledge leaves it out)."""
    state_units: tuple[str, ...] = ()
    """Unit of each dim of s ("m", "rad/s"), for what a person reads (the keys' help); () if
    the task has none to give (the Gymnasium tasks)."""
    feasible: Callable[[np.ndarray], np.ndarray] | None = None
    """s -> a bool per discrete action: whether the robot can carry it out from s (the puck:
    the workspace does not cut its tool step short); None: every action, always. Read where
    AgentConfig.iidm_feasible is set."""
    action_dim: int = 0
    """Values of a continuous action, each in [-1, 1]; 0 for a discrete action set."""
    taut_dims: tuple[int, ...] = ()
    """Unobserved dims that a physical bound caps, n(s) aiming at the bound (the puck's d at
    its string's reach): with AgentConfig.taut_from_data the agent aims at least as far as
    the largest value it has seen, so a string lengthened unannounced is found."""

    def __post_init__(self) -> None:
        n = len(self.state_names)
        if not self.observed or any(not 0 <= i < n for i in self.observed):
            raise ValueError(
                f"{self.name}: observed {self.observed} must index a state of {n} dims"
            )
        if len(set(self.observed)) != len(self.observed):
            raise ValueError(f"{self.name}: observed {self.observed} repeats a dim")
        if len(self.e_o) != len(self.observed):
            raise ValueError(
                f"{self.name}: e_o has {len(self.e_o)} entries, expected one per observed dim "
                f"({len(self.observed)})"
            )
        if len(self.weights) != n:
            raise ValueError(f"{self.name}: weights has {len(self.weights)} entries, expected {n}")
        if self.action_dim < 0 or (self.action_dim > 0) == (self.num_actions > 0):
            raise ValueError(
                f"{self.name}: give num_actions >= 1 (discrete) or action_dim >= 1 (continuous), "
                f"not {self.num_actions} and {self.action_dim}"
            )
        if not set(self.taut_dims) <= set(self.unobserved):
            raise ValueError(f"{self.name}: taut_dims {self.taut_dims} must be unobserved dims")
        if len(set(self.taut_dims)) != len(self.taut_dims):
            raise ValueError(f"{self.name}: taut_dims {self.taut_dims} repeats a dim")
        if set(self.taut_dims) & set(self.angular):
            raise ValueError(f"{self.name}: taut_dims {self.taut_dims} must be lengths, not angles")
        if self.action_values and len(self.action_values) != self.num_actions:
            raise ValueError(f"{self.name}: action_values must list all {self.num_actions} actions")
        if self.state_units and len(self.state_units) != n:
            raise ValueError(
                f"{self.name}: state_units has {len(self.state_units)} entries, expected {n}"
            )
        if any(not 0 <= i < n for i in self.angular):
            raise ValueError(f"{self.name}: angular {self.angular} must index a state of {n} dims")

    def unwrap_next(self, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
        """s_next with each angular dim moved by whole turns to within pi of s.

        f learns the change of the state: an angle that crosses +-pi changes by
        a small step, not by ~2 pi, which would be a target a hundred times
        larger than any other and would wreck f's training.
        """
        if not self.angular:
            return s_next
        out = np.array(s_next, dtype=np.float64)
        idx = list(self.angular)
        turns = np.round((out[..., idx] - np.asarray(s)[..., idx]) / (2 * np.pi))
        out[..., idx] -= 2 * np.pi * turns
        return out

    @property
    def continuous(self) -> bool:
        return self.action_dim > 0

    def with_continuous_actions(self, action_dim: int) -> TaskSpec:
        """This task with a continuous action box of `action_dim` values in place of its
        discrete set (the native actions its discrete levels were drawn from)."""
        return replace(self, num_actions=0, action_values=(), action_dim=action_dim)

    @property
    def state_dim(self) -> int:
        return len(self.state_names)

    @property
    def obs_dim(self) -> int:
        return len(self.observed)

    @property
    def unobserved(self) -> tuple[int, ...]:
        return tuple(i for i in range(self.state_dim) if i not in self.observed)


class TrueDynamics(Protocol):
    """The true-FDM hook: the environment's own physics stepped from a copy.

    Given states `s` (B, state_dim) and action indices `a` (B,), returns the
    next states (B, state_dim) without touching the live environment.
    """

    def __call__(self, s: np.ndarray, a: np.ndarray) -> np.ndarray: ...
