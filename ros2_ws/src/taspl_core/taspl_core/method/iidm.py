"""Indirect inverse dynamics: the action whose predicted next state is closest to the target.

    a = argmin_a || w * ([o_des, n(s)] - f(s, a)) ||

For a discrete action set every action is scored in one batched forward pass
of f; for a continuous one, candidates are drawn uniformly from the action box
(thesis §4-2). `w` masks and weighs the state dims; `n(s)` gives the target of
the unobserved dims u (e.g. `keep_unobserved` for u_t, `fixed_prior(u_0)`).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from taspl_core.method.task_spec import NullPrior, TaskSpec, TrueDynamics

AllActionsModel = Callable[[np.ndarray], np.ndarray]
"""s (state_dim,) -> next states under every discrete action (num_actions, state_dim)."""


def keep_unobserved(spec: TaskSpec) -> NullPrior:
    """n(s) = u_t: change the unobserved dims as little as possible."""
    idx = np.asarray(spec.unobserved, dtype=int)
    return lambda s: np.asarray(s)[idx]


def fixed_prior(u0: np.ndarray) -> NullPrior:
    """n(s) = u_0: hold the unobserved dims at a fixed reference."""
    u0 = np.asarray(u0, dtype=np.float64)
    return lambda s: u0


def true_model(dynamics: TrueDynamics, num_actions: int) -> AllActionsModel:
    """Adapt the environment's true dynamics to score all actions from one state."""
    actions = np.arange(num_actions)

    def all_actions(s: np.ndarray) -> np.ndarray:
        return dynamics(np.repeat(np.atleast_2d(s), num_actions, axis=0), actions)

    return all_actions


class IIDM:
    """Discrete IIDM over a model of the next state under every action."""

    def __init__(
        self,
        spec: TaskSpec,
        model: AllActionsModel,
        weights: np.ndarray | None = None,
        null_prior: NullPrior | None = None,
    ):
        self.spec = spec
        self.model = model
        self.observed = np.asarray(spec.observed, dtype=int)
        self.unobserved = np.asarray(spec.unobserved, dtype=int)
        w = np.asarray(spec.weights if weights is None else weights, dtype=np.float64)
        if w.shape != (spec.state_dim,):
            raise ValueError(
                f"{spec.name}: w has shape {w.shape}, expected ({spec.state_dim},), one weight "
                f"per state dim {spec.state_names}"
            )
        self.w2 = w**2
        self.null_prior = null_prior if null_prior is not None else spec.null_prior
        if self.unobserved.size and self.null_prior is None:
            raise ValueError(
                f"{spec.name}: unobserved dims {[spec.state_names[i] for i in self.unobserved]} "
                "need a null-space prior n(s)"
            )
        self._target = np.zeros(spec.state_dim)

    def target(self, s: np.ndarray, o_des: np.ndarray) -> np.ndarray:
        """[o_des, n(s)] laid out in state order."""
        t = self._target
        t[self.observed] = o_des
        if self.unobserved.size:
            u = np.asarray(self.null_prior(s), dtype=np.float64)
            if u.shape != (self.unobserved.size,):
                names = [self.spec.state_names[i] for i in self.unobserved]
                raise ValueError(
                    f"{self.spec.name}: n(s) returned shape {u.shape}, expected "
                    f"({self.unobserved.size},) for {names}"
                )
            t[self.unobserved] = u
        return t

    def costs(self, s: np.ndarray, o_des: np.ndarray) -> np.ndarray:
        """Weighted squared distance of each action's predicted next state to the target."""
        return ((self.target(s, o_des) - self.model(s)) ** 2) @ self.w2

    def __call__(self, s: np.ndarray, o_des: np.ndarray) -> int:
        return int(np.argmin(self.costs(s, o_des)))


class ContinuousIIDM:
    """IIDM for a continuous action box: score `n_samples` uniform candidates per decision.

    `model(s, actions)` returns the next state for each candidate row of `actions`.
    """

    def __init__(
        self,
        spec: TaskSpec,
        model: Callable[[np.ndarray, np.ndarray], np.ndarray],
        low: np.ndarray,
        high: np.ndarray,
        n_samples: int = 64,
        rng: np.random.Generator | None = None,
        weights: np.ndarray | None = None,
        null_prior: NullPrior | None = None,
    ):
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        self.n_samples = n_samples
        self.rng = rng or np.random.default_rng(0)
        self._model = model
        self._candidates = np.empty((n_samples, self.low.size))
        self._core = IIDM(spec, lambda s: self._model(s, self._candidates), weights, null_prior)

    def __call__(self, s: np.ndarray, o_des: np.ndarray) -> np.ndarray:
        self._candidates = self.rng.uniform(
            self.low, self.high, size=(self.n_samples, self.low.size)
        )
        return self._candidates[int(np.argmin(self._core.costs(s, o_des)))]
