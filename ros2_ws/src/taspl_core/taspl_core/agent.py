"""A PILOTING agent that is stepped from outside, one control tick at a time.

The benchmark loops in `taspl_core.algorithms` own their Gymnasium
environment; a robot does not hand over its world like that. This agent is
the same method (thesis Alg. 6 / appendix B Alg. 1) turned inside out for the
learner node and for retraining from bags: each tick it is given the state
(and the teacher's correction, if any) and returns the action, learning as it
goes according to its mode. A robot calls act(), sends the command, then
learn(): the updates of pi_o that cannot change this tick's action are kept
off the path from state to command.

Modes:
  explore           random actions; every transition trains f (the initial FDM phase)
  teach             pi_o acts through the IIDM; a correction h gives o_hat = o + h * e_o,
                    one immediate update of pi_o, and a batch update every T steps
  execute           pi_o and f act, nothing learns, corrections are ignored
  relearn_dynamics  pi_o frozen, corrections ignored; only f learns from what happens
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from taspl_core import checkpoints
from taspl_core.buffers import demo_buffer, experience_buffer
from taspl_core.config import NetConfig
from taspl_core.iidm import IIDM
from taspl_core.models import ForwardModel, TaskPolicy, Trainer, fdm_loss, policy_loss
from taspl_core.task_spec import TaskSpec

MODES = ("explore", "teach", "execute", "relearn_dynamics")
POLICY_FILE = "policy.pt"
DYNAMICS_FILE = "dynamics.pt"


@dataclass(frozen=True)
class AgentConfig:
    """Learning settings of the agent; the learner node's YAML fills these."""

    policy: NetConfig = field(default_factory=lambda: NetConfig((32, 32), 0.005, 32))
    fdm: NetConfig = field(default_factory=lambda: NetConfig((32, 32), 0.0025, 32))
    t_update: int = 10
    policy_batch_updates: int = 5
    fdm_updates_per_step: int = 1
    online_fdm_in_teach: bool = True
    buffer_demo: int = 4000
    buffer_experience: int = 20000


def agent_config_from(params: Mapping[str, Any]) -> AgentConfig:
    """An AgentConfig from the learner's flat parameters; those missing keep their defaults."""
    d = AgentConfig()
    get = params.get
    return AgentConfig(
        policy=NetConfig(
            tuple(get("policy_layers", d.policy.layers)),
            get("policy_lr", d.policy.lr),
            get("policy_batch", d.policy.batch),
        ),
        fdm=NetConfig(
            tuple(get("fdm_layers", d.fdm.layers)),
            get("fdm_lr", d.fdm.lr),
            get("fdm_batch", d.fdm.batch),
        ),
        t_update=get("t_update", d.t_update),
        policy_batch_updates=get("policy_batch_updates", d.policy_batch_updates),
        fdm_updates_per_step=get("fdm_updates_per_step", d.fdm_updates_per_step),
        online_fdm_in_teach=get("online_fdm_in_teach", d.online_fdm_in_teach),
        buffer_demo=get("buffer_demo", d.buffer_demo),
        buffer_experience=get("buffer_experience", d.buffer_experience),
    )


@dataclass
class Decision:
    action: int
    o_des: np.ndarray
    corrected: bool


@contextmanager
def torch_seeded(seed: int) -> Iterator[None]:
    """Draw initial weights from `seed` alone, leaving torch's global generator as it was:
    the same seed gives the same networks in every process (a graph run is repeatable)."""
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        yield


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}; valid: {', '.join(MODES)}")
    return mode


class PilotingAgent:
    def __init__(
        self,
        spec: TaskSpec,
        state_scale: tuple[float, ...],
        delta_scale: tuple[float, ...],
        cfg: AgentConfig | None = None,
        seed: int = 0,
        mode: str = "explore",
    ) -> None:
        self.spec = spec
        self.cfg = cfg or AgentConfig()
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.observed = np.asarray(spec.observed)
        self.e_o = np.asarray(spec.e_o)
        self.state_scale = tuple(state_scale)
        self.delta_scale = tuple(delta_scale)
        with torch_seeded(seed):
            self.policy = TaskPolicy(
                spec.obs_dim,
                self.cfg.policy.layers,
                [state_scale[i] for i in spec.observed],
                spec.e_o,
            )
        self.fdm = self._new_fdm()
        self.demos = demo_buffer(spec.obs_dim, self.cfg.buffer_demo)
        self.experience = experience_buffer(spec.state_dim, self.cfg.buffer_experience)
        self.policy_trainer = Trainer(self.policy, self.cfg.policy.lr)
        self.mode = check_mode(mode)
        self.steps = 0
        self.corrections = 0
        self.ignored_corrections = 0
        self.fdm_loss = float("nan")
        self.policy_loss = float("nan")
        self._prev: tuple[np.ndarray, int] | None = None
        self._owed_correction: tuple[np.ndarray, np.ndarray] | None = None
        self._owed_batch = False

    def _new_fdm(self) -> ForwardModel:
        with torch_seeded(self.seed + 1):
            self.fdm = ForwardModel(
                self.spec.state_dim,
                self.spec.num_actions,
                self.cfg.fdm.layers,
                self.state_scale,
                self.delta_scale,
            )
        self.fdm_trainer = Trainer(self.fdm, self.cfg.fdm.lr)
        self.iidm = IIDM(self.spec, self.fdm.predict_all)
        return self.fdm

    def set_mode(self, mode: str) -> None:
        self.learn()
        self.mode = check_mode(mode)

    def reset_dynamics(self) -> None:
        """Forget f and E: learn the dynamics of a changed world from scratch."""
        self._new_fdm()
        self.experience = experience_buffer(self.spec.state_dim, self.cfg.buffer_experience)

    def end_episode(self) -> None:
        """The next state is a reset, not the outcome of the last action."""
        self._prev = None

    def step(self, s: np.ndarray, h: np.ndarray | None = None) -> Decision:
        """One whole tick, act() then learn(), for loops with no command to send in between."""
        decision = self.act(s, h)
        self.learn()
        return decision

    def act(self, s: np.ndarray, h: np.ndarray | None = None) -> Decision:
        """The action for state `s`, with the correction `h` if the teacher gave one.

        f first learns the transition that led to `s` (the IIDM must choose with
        it, as in Alg. 6); the updates of pi_o that this tick owes cannot change
        its action, so they wait for learn(), which a robot calls once the
        command is sent (a tick not yet learned from is learned from first).
        """
        self.learn()
        s = np.asarray(s, dtype=np.float64)
        self._learn_dynamics_from(s)
        o = s[self.observed]
        corrected = False
        if self.mode == "explore":
            action = int(self.rng.integers(self.spec.num_actions))
            o_des = o.copy()
        else:
            o_des = self.policy.predict(o)
            has_h = h is not None and bool(np.any(h))
            if has_h and self.mode == "teach":
                o_des = o + np.asarray(h) * self.e_o
                self._owed_correction = (o, o_des.copy())
                self.corrections += 1
                corrected = True
            elif has_h:
                self.ignored_corrections += 1
            action = self.iidm(s, o_des)
        self.steps += 1
        self._owed_batch = self.mode == "teach" and self.steps % self.cfg.t_update == 0
        self._prev = (s, action)
        return Decision(action, o_des, corrected)

    def learn(self) -> None:
        """The pi_o updates owed by the last act(): the immediate update on its
        correction, then, every T steps, the batch updates."""
        if self._owed_correction is not None:
            self._immediate_update(*self._owed_correction)
            self._owed_correction = None
        if self._owed_batch and len(self.demos):
            for _ in range(self.cfg.policy_batch_updates):
                self.fit_policy_step()
        self._owed_batch = False

    def _learns_dynamics(self) -> bool:
        return self.mode in ("explore", "relearn_dynamics") or (
            self.mode == "teach" and self.cfg.online_fdm_in_teach
        )

    def _learn_dynamics_from(self, s: np.ndarray) -> None:
        if self._prev is None or not self._learns_dynamics():
            return
        s_prev, a_prev = self._prev
        self.add_transition(s_prev, a_prev, s)
        if len(self.experience) >= self.cfg.fdm.batch:
            for _ in range(self.cfg.fdm_updates_per_step):
                self.fit_dynamics_step()

    def add_transition(self, s: np.ndarray, a: int, s_next: np.ndarray) -> None:
        """Store (s, a, s') in E, angles taken the short way round (TaskSpec.unwrap_next)."""
        self.experience.add(s, a, self.spec.unwrap_next(s, s_next))

    def fit_dynamics_step(self) -> float:
        s, a, s2 = self.experience.sample(self.cfg.fdm.batch, self.rng)
        self.fdm_loss = self.fdm_trainer.step(fdm_loss(self.fdm, s, a, s2))
        return self.fdm_loss

    def fit_policy_step(self) -> float:
        """One batch update of pi_o on D (the every-T-steps update of Alg. 6)."""
        batch = self.demos.sample(self.cfg.policy.batch, self.rng)
        self.policy_loss = self.policy_trainer.step(policy_loss(self.policy, *batch))
        return self.policy_loss

    def _immediate_update(self, o: np.ndarray, o_hat: np.ndarray) -> None:
        self.demos.add(o, o_hat)
        o_b, t_b = self.demos.sample(self.cfg.policy.batch - 1, self.rng)
        self.policy_loss = self.policy_trainer.step(
            policy_loss(self.policy, np.vstack([o, o_b]), np.vstack([o_hat, t_b]))
        )

    def save(self, directory: Path, which: str = "both") -> list[Path]:
        """Write policy.pt and/or dynamics.pt, each atomically (write, then rename)."""
        self.learn()
        directory = Path(directory)
        saved = []
        for _, model, name in self._models(which):
            final = directory / name
            tmp = final.with_suffix(".tmp")
            checkpoints.save(tmp, model, self.spec.name, self.spec.state_names)
            tmp.replace(final)
            saved.append(final)
        return saved

    def load(self, directory: Path, which: str = "both") -> list[Path]:
        """Load checkpoints checked against this task; on any error keep the current models."""
        self.learn()
        directory = Path(directory)
        loaded = []
        expected = {
            "policy": {"obs_dim": self.spec.obs_dim},
            "fdm": {"state_dim": self.spec.state_dim, "num_actions": self.spec.num_actions},
        }
        models = {}
        for kind, _, name in self._models(which):
            path = directory / name
            model, meta = checkpoints.load(path, kind, **expected[kind])
            if meta.get("task") and meta["task"] != self.spec.name:
                raise ValueError(
                    f"{path}: trained for task {meta['task']!r}, not {self.spec.name!r}"
                )
            models[kind] = model
            loaded.append(path)
        if "policy" in models:
            self.policy = models["policy"]
            self.policy_trainer = Trainer(self.policy, self.cfg.policy.lr)
        if "fdm" in models:
            self.fdm = models["fdm"]
            self.fdm_trainer = Trainer(self.fdm, self.cfg.fdm.lr)
            self.iidm = IIDM(self.spec, self.fdm.predict_all)
        return loaded

    def _models(self, which: str) -> list[tuple[str, object, str]]:
        choices = {
            "policy": [("policy", self.policy, POLICY_FILE)],
            "dynamics": [("fdm", self.fdm, DYNAMICS_FILE)],
        }
        choices["both"] = choices["policy"] + choices["dynamics"]
        if which not in choices:
            raise ValueError(f"unknown model {which!r}; valid: {', '.join(choices)}")
        return choices[which]
