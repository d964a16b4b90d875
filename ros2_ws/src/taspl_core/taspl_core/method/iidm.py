"""Indirect inverse dynamics: the action whose predicted next state is closest to the target.

    a = argmin_a || w * ([o_des, n(s)] - f(s, a)) ||

For a discrete action set every action is scored in one batched forward pass
of f; for a continuous one, candidates are drawn uniformly from the action box
(thesis §4-2). `w` masks and weighs the state dims; `n(s)` gives the target of
the unobserved dims u (e.g. `keep_unobserved` for u_t, `fixed_prior(u_0)`), or,
where the task has one and the IIDM is asked to, `n(s, o_des)` (`steer_prior`:
the unobserved dims o_des needs, such as the puck's string turned towards it).

Two settings beyond the thesis (`AgentConfig`): `horizon` k holds each action
for k control periods through f and scores the state after the last, so an
action whose effect shows only after a delay (a string taking up slack) can
win; and, with an ensemble f (`models.FdmEnsemble`), `uncertainty` adds the
members' weighted spread to each action's cost, so the argmin avoids actions
whose outcome f does not know (or, negative, seeks them out while f relearns).
Angular dims are compared the short way round.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from taspl_core.method.task_spec import NullPrior, TaskSpec, TrueDynamics

AllActionsModel = Callable[[np.ndarray], np.ndarray]
"""s (state_dim,) -> next states under every discrete action (num_actions, state_dim);
given (num_actions, state_dim), one state per action, each row's next state under its
own action (how the look-ahead holds an action). An ensemble f returns
(members, num_actions, state_dim)."""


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
        s = np.asarray(s)
        return dynamics(np.repeat(s[None], num_actions, axis=0) if s.ndim == 1 else s, actions)

    return all_actions


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles (differences) to (-pi, pi]."""
    return np.angle(np.exp(1j * angle))


class IIDM:
    """Discrete IIDM over a model of the next state under every action."""

    def __init__(
        self,
        spec: TaskSpec,
        model: AllActionsModel,
        weights: np.ndarray | None = None,
        null_prior: NullPrior | None = None,
        steer: bool = False,
        horizon: int = 1,
        uncertainty: float = 0.0,
    ):
        """`steer`: the unobserved target from the task's n(s, o_des) (`spec.steer_prior`);
        `horizon`: periods each action is held through f; `uncertainty`: cost per unit of
        an ensemble f's weighted spread (negative: a bonus, to seek it out)."""
        if horizon < 1:
            raise ValueError(f"the IIDM's horizon is at least one control period, not {horizon}")
        if steer and spec.steer_prior is None:
            raise ValueError(f"{spec.name} has no n(s, o_des) (steer_prior) to steer with")
        self.spec = spec
        self.model = model
        self.steer = steer
        self.horizon = horizon
        self.uncertainty = uncertainty
        self.angular = np.asarray(spec.angular, dtype=int)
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
            prior = self.spec.steer_prior(s, o_des) if self.steer else self.null_prior(s)
            u = np.asarray(prior, dtype=np.float64)
            if u.shape != (self.unobserved.size,):
                names = [self.spec.state_names[i] for i in self.unobserved]
                raise ValueError(
                    f"{self.spec.name}: n(s) returned shape {u.shape}, expected "
                    f"({self.unobserved.size},) for {names}"
                )
            t[self.unobserved] = u
        return t

    def predict(self, s: np.ndarray) -> np.ndarray:
        """The state after `horizon` periods under each action held, as f predicts it."""
        pred = self.model(s)
        for _ in range(self.horizon - 1):
            if self.angular.size:  # f learned from angles in (-pi, pi]
                pred[..., self.angular] = _wrap(pred[..., self.angular])
            pred = self.model(pred)
        return pred

    def costs(
        self, s: np.ndarray, o_des: np.ndarray, uncertainty: float | None = None
    ) -> np.ndarray:
        """Weighted squared distance of each action's predicted state to the target (an
        ensemble: of the members' mean, plus `uncertainty` (default: this IIDM's) times
        their weighted variance)."""
        pred = self.predict(s)
        diff = self.target(s, o_des) - pred
        if pred.ndim == 2:
            if self.angular.size:
                diff[..., self.angular] = _wrap(diff[..., self.angular])
            return diff**2 @ self.w2
        if self.angular.size:  # members' angles about the first member's, then averaged
            first = _wrap(diff[:1, :, self.angular])
            diff[..., self.angular] = first + _wrap(diff[..., self.angular] - first)
        mean = diff.mean(axis=0)
        spread = ((diff - mean) ** 2).mean(axis=0) @ self.w2
        if self.angular.size:
            mean[..., self.angular] = _wrap(mean[..., self.angular])
        weight = self.uncertainty if uncertainty is None else uncertainty
        return mean**2 @ self.w2 + weight * spread

    def __call__(self, s: np.ndarray, o_des: np.ndarray, uncertainty: float | None = None) -> int:
        return int(np.argmin(self.costs(s, o_des, uncertainty)))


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
