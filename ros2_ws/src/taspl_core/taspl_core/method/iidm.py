"""Indirect inverse dynamics: the action whose predicted next state is closest to the target.

    a = argmin_a || w * ([o_des, n(s)] - f(s, a)) ||

For a discrete action set every action is scored in one batched forward pass
of f (the thesis). Beyond it, `CemIIDM` searches a continuous action box by the
cross-entropy method: each iteration scores a batch of candidates in one pass
of f, with the same cost, and refits a Gaussian to the best of them, starting
from the previous decision. `w` masks and weighs the state dims; `n(s)` gives the target of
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
from dataclasses import dataclass

import numpy as np

from taspl_core.method.task_spec import NullPrior, TaskSpec, TrueDynamics

AllActionsModel = Callable[[np.ndarray], np.ndarray]
"""s (state_dim,) -> next states under every discrete action (num_actions, state_dim);
given (num_actions, state_dim), one state per action, each row's next state under its
own action (how the look-ahead holds an action). An ensemble f returns
(members, num_actions, state_dim)."""
CandidatesModel = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""(s, actions (N, action_dim)) -> the next state under each continuous action (N, state_dim),
from one state or one per row (an ensemble: (members, N, state_dim), per member too)."""
ActionsModel = AllActionsModel | CandidatesModel
"""f as the IIDM asks it: over every discrete action, or over given continuous ones."""
Action = int | np.ndarray
"""A discrete action's index, or a continuous action's values in [-1, 1]."""


def keep_unobserved(spec: TaskSpec) -> NullPrior:
    """n(s) = u_t: change the unobserved dims as little as possible."""
    idx = np.asarray(spec.unobserved, dtype=int)
    return lambda s: np.asarray(s)[idx]


def fixed_prior(u0: np.ndarray) -> NullPrior:
    """n(s) = u_0: hold the unobserved dims at a fixed reference."""
    u0 = np.asarray(u0, dtype=np.float64)
    return lambda s: u0


def true_model(dynamics: TrueDynamics, num_actions: int) -> ActionsModel:
    """Adapt the environment's true dynamics to score all actions from one state (with
    `num_actions` 0, the given continuous candidates)."""
    if num_actions == 0:
        return lambda s, a: dynamics(np.broadcast_to(s, (len(a), np.shape(s)[-1])), a)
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
        feasible: bool = False,
    ):
        """`steer`: the unobserved target from the task's n(s, o_des) (`spec.steer_prior`);
        `horizon`: periods each action is held through f; `uncertainty`: cost per unit of
        an ensemble f's weighted spread (negative: a bonus, to seek it out); `feasible`:
        only the actions the task's `spec.feasible` allows from s are chosen."""
        if horizon < 1:
            raise ValueError(f"the IIDM's horizon is at least one control period, not {horizon}")
        if steer and spec.steer_prior is None:
            raise ValueError(f"{spec.name} has no n(s, o_des) (steer_prior) to steer with")
        if feasible and spec.feasible is None:
            raise ValueError(f"{spec.name} does not say which actions are feasible (feasible)")
        self.feasible = spec.feasible if feasible else None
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
        self.taut_dims = np.asarray(spec.taut_dims, dtype=int)

    def target(
        self, s: np.ndarray, o_des: np.ndarray, floor: np.ndarray | None = None
    ) -> np.ndarray:
        """[o_des, n(s)] laid out in state order; `floor`: the least target of each of
        spec.taut_dims (the agent's, from what it has seen)."""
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
            if floor is not None:
                t[self.taut_dims] = np.maximum(t[self.taut_dims], floor)
        return t

    def predict(self, s: np.ndarray) -> np.ndarray:
        """The state after `horizon` periods under each action held, as f predicts it."""
        return self._held(self.model, s)

    def _held(self, step: Callable[[np.ndarray], np.ndarray], s: np.ndarray) -> np.ndarray:
        """`step` (one period under each action) taken `horizon` times from `s`."""
        pred = step(s)
        for _ in range(self.horizon - 1):
            if self.angular.size:  # f learned from angles in (-pi, pi]
                pred[..., self.angular] = _wrap(pred[..., self.angular])
            pred = step(pred)
        return pred

    def costs(
        self,
        s: np.ndarray,
        o_des: np.ndarray,
        uncertainty: float | None = None,
        *,
        floor: np.ndarray | None = None,
    ) -> np.ndarray:
        """Weighted squared distance of each action's predicted state to the target (an
        ensemble: of the members' mean, plus `uncertainty` (default: this IIDM's) times
        their weighted variance); `floor` as `target`'s."""
        return self.score(self.target(s, o_des, floor), self.predict(s), uncertainty)

    def score(
        self, target: np.ndarray, pred: np.ndarray, uncertainty: float | None = None
    ) -> np.ndarray:
        """The cost of each predicted outcome in `pred` (see `costs`)."""
        diff = target - pred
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

    def __call__(
        self,
        s: np.ndarray,
        o_des: np.ndarray,
        uncertainty: float | None = None,
        *,
        floor: np.ndarray | None = None,
        exclude: int | None = None,
    ) -> int:
        """The argmin over the feasible actions; `exclude`: an action not to take (it left
        the robot standing still)."""
        costs = self.costs(s, o_des, uncertainty, floor=floor)
        if exclude is not None or self.feasible is not None:
            costs = costs.copy()
            if self.feasible is not None:
                costs[~self.feasible(s)] = np.inf
            if exclude is not None:
                costs[exclude] = np.inf
        return int(np.argmin(costs))


@dataclass
class CemSearch:
    """One stream of CEM decisions: the generator its candidates come from and the last
    decision, where its next search starts (evaluation keeps its own, so it changes
    nothing of the stream that acts and learns)."""

    rng: np.random.Generator
    warm: np.ndarray | None = None


class CemIIDM(IIDM):
    """The IIDM over a continuous action box [-1, 1]^d, by the cross-entropy method.

    Each of `iterations` rounds draws `samples` candidates from a Gaussian (clipped to the
    box), scores them with the discrete IIDM's cost in one batched pass of f, and refits
    the Gaussian to the `elites` best; the first round is centred on the last decision
    (a warm start: the best action moves little from one control period to the next),
    and the centre of each round is itself a candidate, so the answer never gets worse
    than the warm start's. The draws come from the search's generator alone: a seed
    repeats bit for bit.
    """

    def __init__(
        self,
        spec: TaskSpec,
        model: CandidatesModel,
        search: CemSearch,
        *,
        samples: int,
        elites: int,
        iterations: int,
        std: float,
        **kwargs: object,
    ):
        """`std`: the first round's spread, in units of the box's half-width (the values'
        defaults and why: AgentConfig's cem_*); `kwargs` as the discrete IIDM's (weights,
        null_prior, steer, horizon, uncertainty)."""
        if not spec.continuous:
            raise ValueError(f"{spec.name} has discrete actions: the CEM IIDM needs an action box")
        if not 1 <= elites <= samples or iterations < 1 or not std > 0:
            raise ValueError(
                "the CEM IIDM needs 1 <= elites <= samples, iterations >= 1 and std > 0: "
                f"got elites {elites}, samples {samples}, iterations {iterations}, std {std}"
            )
        super().__init__(spec, lambda s: s, **kwargs)
        self.model = model
        self.search = search
        self.samples, self.elites, self.iterations, self.std = samples, elites, iterations, std

    def predict(self, s: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """The state after `horizon` periods under each candidate action (a row) held."""
        actions = np.asarray(actions, dtype=np.float32)
        return self._held(lambda x: self.model(x, actions), s)

    def __call__(
        self,
        s: np.ndarray,
        o_des: np.ndarray,
        uncertainty: float | None = None,
        *,
        floor: np.ndarray | None = None,
        search: CemSearch | None = None,
    ) -> np.ndarray:
        """The action for `s`, from `search` (default: this IIDM's own stream)."""
        search = self.search if search is None else search
        target = self.target(s, o_des, floor).copy()
        start = np.zeros(self.spec.action_dim) if search.warm is None else search.warm
        mean, std = start, np.full(self.spec.action_dim, self.std)
        best, best_cost = start, np.inf
        for _ in range(self.iterations):
            noise = search.rng.standard_normal((self.samples, self.spec.action_dim))
            candidates = np.clip(mean + std * noise, -1.0, 1.0)
            candidates[0] = mean
            cost = self.score(target, self.predict(s, candidates), uncertainty)
            elite = np.argpartition(cost, self.elites - 1)[: self.elites]
            top = elite[np.argmin(cost[elite])]
            if cost[top] < best_cost:
                best, best_cost = candidates[top], cost[top]
            mean, std = candidates[elite].mean(axis=0), candidates[elite].std(axis=0)
        search.warm = best.copy()
        return best.copy()
