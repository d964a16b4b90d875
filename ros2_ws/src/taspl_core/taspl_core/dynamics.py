"""How an agent gets its forward dynamics model: the FDM strategies of §5-3-1 and §5-4-1.

true          the environment's own physics, stepped from a copy of the state
online        learned from scratch while acting, no initial phase
offline       learned first from N_e random-policy steps, then kept updating online
online-init   as online, but starting from the original environment's model
offline-init  as offline, but starting from the original environment's model
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import torch

from taspl_core.buffers import experience_buffer
from taspl_core.config import EnvDefaults
from taspl_core.gym_tasks import TaskEnv
from taspl_core.iidm import AllActionsModel, true_model
from taspl_core.models import ForwardModel, Trainer, fdm_loss
from taspl_core.rollout import rollout

FDM_STRATEGIES = ("true", "online", "offline", "online-init", "offline-init")


def check_strategy(name: str) -> str:
    if name not in FDM_STRATEGIES:
        raise ValueError(f"unknown FDM strategy {name!r}; valid: {', '.join(FDM_STRATEGIES)}")
    return name


def new_fdm(env: TaskEnv, cfg: EnvDefaults) -> ForwardModel:
    return ForwardModel(
        env.spec.state_dim,
        env.spec.num_actions,
        cfg.fdm.layers,
        env.task.state_scale,
        env.task.delta_scale,
    )


class Dynamics:
    """The FDM of one agent in one environment, and its experience buffer E."""

    def __init__(
        self,
        env: TaskEnv,
        strategy: str,
        cfg: EnvDefaults,
        rng: np.random.Generator,
        init_from: ForwardModel | None = None,
        online_updates: bool = True,
    ):
        self.env = env
        self.strategy = check_strategy(strategy)
        self.cfg = cfg
        self.rng = rng
        self.online_updates = online_updates and strategy != "true"
        self.fdm: ForwardModel | None = None
        self._seen = 0
        self.buffer = experience_buffer(env.spec.state_dim, cfg.buffer_experience)
        if strategy == "true":
            self.model: AllActionsModel = true_model(env.true_dynamics(), env.spec.num_actions)
            return
        if strategy.endswith("-init") and init_from is not None:
            self.fdm = copy.deepcopy(init_from)
        else:
            self.fdm = new_fdm(env, cfg)
        self.trainer = Trainer(self.fdm, cfg.fdm.lr)
        self.model = self.fdm.predict_all

    def explore(self, seed: int, act: Callable[[np.ndarray], int] | None = None) -> int:
        """Initial model-learning phase (offline strategies): N_e steps, then fit f. The
        steps are random (pi_rand) unless `act` is given (fdm_coverage's reference f)."""
        if not self.strategy.startswith("offline"):
            return 0
        env, n = self.env, self.cfg.n_explore

        def random_action(_: np.ndarray) -> int:
            return int(self.rng.integers(env.spec.num_actions))

        for s, a, s2, _ in rollout(env, act or random_action, n, seed):
            self.buffer.add(s, a, env.spec.unwrap_next(s, s2))
        for _ in range(self.cfg.fdm_init_updates):
            self.update()
        return n

    def update(self) -> None:
        s, a, s2 = self.buffer.sample(self.cfg.fdm.batch, self.rng)
        self.trainer.step(fdm_loss(self.fdm, s, a, s2))

    def observe(self, s: np.ndarray, a: int, s2: np.ndarray) -> None:
        """Store a transition; with online updates, every T_update steps train f on E."""
        if self.strategy == "true":
            return
        self.buffer.add(s, a, self.env.spec.unwrap_next(s, s2))
        self._seen += 1
        if self.online_updates and self._seen % self.cfg.t_update == 0:
            for _ in range(self.cfg.fdm_online_updates):
                self.update()


def set_torch_threads() -> None:
    """Workers run many small models side by side: one thread each is fastest."""
    torch.set_num_threads(1)
