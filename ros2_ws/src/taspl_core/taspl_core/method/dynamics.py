"""f and its experience buffer E, obtained by one of the FDM strategies of §5-1.

true          the environment's own physics (no learning)
online        learned from scratch while acting, no initial phase
offline       learned first from N_e random-policy steps, then kept updating online
online-init   as online, but starting from the original environment's model
offline-init  as offline, but starting from the original environment's model

One schedule for every strategy and every caller (bench and the learner node):
while the agent acts and f learns, each transition goes into E and every T
transitions f takes `fdm_online_updates` gradient steps (Alg. 1 line 20). The
thesis's schedule; it also keeps f's learning off T-1 of every T control ticks.
(Retraining from bags fits f on a whole E instead.)
"""

from __future__ import annotations

import copy

import numpy as np

from taspl_core.method.buffers import RingBuffer, experience_buffer
from taspl_core.method.iidm import Action, ActionsModel
from taspl_core.method.models import FDM, FdmEnsemble, ForwardModel, Trainer, fdm_loss
from taspl_core.method.settings import AgentConfig
from taspl_core.method.task_spec import TaskSpec

FDM_STRATEGIES = ("true", "online", "offline", "online-init", "offline-init")


def check_strategy(name: str) -> str:
    if name not in FDM_STRATEGIES:
        raise ValueError(f"unknown FDM strategy {name!r}; valid: {', '.join(FDM_STRATEGIES)}")
    return name


def new_fdm(
    spec: TaskSpec, state_scale: tuple[float, ...], delta_scale: tuple[float, ...], cfg: AgentConfig
) -> FDM:
    """A fresh f for `spec`, one model or cfg.fdm_ensemble of them (weights from torch's
    generator as it stands, member after member)."""
    if cfg.fdm_ensemble < 1:
        raise ValueError(f"fdm_ensemble is the number of forward models, >= 1: {cfg.fdm_ensemble}")
    members = [
        ForwardModel(
            spec.state_dim,
            spec.num_actions,
            cfg.fdm.layers,
            state_scale,
            delta_scale,
            action_dim=spec.action_dim,
        )
        for _ in range(cfg.fdm_ensemble)
    ]
    return members[0] if len(members) == 1 else FdmEnsemble(members)


def actions_model(fdm: FDM, spec: TaskSpec) -> ActionsModel:
    """f as the IIDM asks it: over every discrete action, or over given continuous ones."""
    return fdm.predict_candidates if spec.continuous else fdm.predict_all


def uniform_action(spec: TaskSpec, rng: np.random.Generator) -> Action:
    """An action drawn uniformly: an index of the discrete set, or a point of the box."""
    if spec.continuous:
        return rng.uniform(-1.0, 1.0, spec.action_dim)
    return int(rng.integers(spec.num_actions))


class Dynamics:
    """The agent's f (or the true model), its buffer E and its update schedule."""

    def __init__(
        self,
        spec: TaskSpec,
        strategy: str,
        cfg: AgentConfig,
        rng: np.random.Generator,
        fdm: FDM | None = None,
        true_model: ActionsModel | None = None,
    ) -> None:
        self.spec = spec
        self.strategy = check_strategy(strategy)
        self.cfg = cfg
        self.rng = rng
        self.loss = float("nan")
        self.buffer = self._new_buffer()
        self._seen = 0
        self.seeded = False
        self.version = 0
        """Bumped whenever f changes (fitted, replaced, reset): what a prediction was made with."""
        if strategy == "true":
            if true_model is None:
                raise ValueError("the 'true' FDM strategy needs the environment's own model")
            self.fdm: FDM | None = None
            self.model: ActionsModel = true_model
            return
        if fdm is None:
            raise ValueError(f"the {strategy!r} FDM strategy needs a forward model to train")
        self._initial = copy.deepcopy(fdm)
        self._bind(fdm)

    def _new_buffer(self) -> RingBuffer:
        spec = self.spec
        return experience_buffer(spec.state_dim, self.cfg.buffer_experience, spec.action_dim)

    def _bind(self, fdm: FDM) -> None:
        self.version += 1
        self.fdm = fdm
        self.trainer = Trainer(fdm, self.cfg.fdm.lr)
        self.model = actions_model(fdm, self.spec)

    @property
    def learns(self) -> bool:
        return self.fdm is not None

    @property
    def needs_explore(self) -> bool:
        """Offline strategies seed f with N_e random steps before acting (once)."""
        offline = self.strategy.startswith("offline")
        return offline and self.cfg.explore_steps > 0 and not self.seeded

    def finish_explore(self) -> None:
        """End of the initial phase: fit f on the N_e samples in E."""
        self.fit(self.cfg.explore_fit_updates)
        self.seeded = True

    def random_action(self, _s: np.ndarray | None = None) -> Action:
        """pi_rand, the behaviour of the initial phase: uniform over the actions (the box)."""
        return uniform_action(self.spec, self.rng)

    def add(self, s: np.ndarray, a: Action, s_next: np.ndarray) -> None:
        """Store (s, a, s') in E, angles taken the short way round (TaskSpec.unwrap_next)."""
        self.buffer.add(s, a, self.spec.unwrap_next(s, s_next))

    def observe(self, s: np.ndarray, a: Action, s_next: np.ndarray) -> None:
        """A transition while acting: into E, and every T-th one trains f (the schedule)."""
        if not self.learns:
            return
        self.add(s, a, s_next)
        self._seen += 1
        if self._seen % self.cfg.t_update == 0:
            self.fit(self.cfg.fdm_online_updates)

    def fit(self, updates: int) -> float:
        """`updates` gradient steps of f on batches of E (an ensemble: a batch per member)."""
        members = self.fdm.num_members if isinstance(self.fdm, FdmEnsemble) else 0
        if updates:
            self.version += 1
        for _ in range(updates):
            if members:
                batches = [self.buffer.sample(self.cfg.fdm.batch, self.rng) for _ in range(members)]
                s, a, s2 = (np.stack(parts) for parts in zip(*batches, strict=True))
            else:
                s, a, s2 = self.buffer.sample(self.cfg.fdm.batch, self.rng)
            self.loss = self.trainer.step(fdm_loss(self.fdm, s, a, s2))
        return self.loss

    def use(self, fdm: FDM) -> None:
        """Act and learn with `fdm` from now on (a loaded checkpoint, fitted already: no
        initial phase); E is kept."""
        self._bind(fdm)
        self.seeded = True

    def reset(self) -> None:
        """Forget what was learned: f back to where this strategy started it, E empty, an
        initial phase again where the strategy has one (the true model forgets nothing)."""
        if not self.learns:
            return
        self.seeded = False
        self._bind(copy.deepcopy(self._initial))
        self.loss = float("nan")
        self.buffer = self._new_buffer()
        self._seen = 0
