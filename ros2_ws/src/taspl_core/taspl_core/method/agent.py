"""The PILOTING agent (thesis Alg. 6, App. B Alg. 1): the one implementation of the method.

The benchmark loop (`algorithms.piloting`), the robot `bench` tasks, the
learner node, retraining from bags and the offline teaching script all drive
this class, so a benchmark measures what the robot runs. It is stepped from
outside, one control tick at a time:

    decision = agent.act(s, h)   # the action for s (h: the teacher's correction, if any)
    ...send decision.action, wait for the next state s'...
    agent.observe(s')            # f learns from (s, a, s') as the mode allows
    agent.learn()                # the pi_o updates this tick owes

`act` keeps pi_o's updates out of the path from state to command; a robot
sends the command before it calls `learn` (a tick not yet learned from is
learned from at the next `act`). Modes:

  explore           random actions; first (the offline strategies) N_e of them into E, then
                    f is fitted and the agent switches itself to the mode it was made for;
                    explore asked for on its own keeps going, f learning online
  teach             pi_o acts through the IIDM; a correction h gives o_hat = o + h * e_o,
                    one immediate update of pi_o, and a batch update every T steps; f learns
                    online too unless cfg.online_fdm_in_teach is off
  execute           pi_o and f act, nothing learns, corrections are ignored (from teach,
                    f first takes cfg.teach_fit_updates steps on E)
  relearn_dynamics  pi_o frozen, corrections ignored; only f learns (the reuse of Alg. 1)

Beyond the thesis, with cfg.detect_dynamics_change the agent in execute watches f's
one-step error (method.change_detection): when it rises, the world changed, and the agent
switches itself to relearn_dynamics (pi_o kept), then back to execute once f's error has
settled; `notice` says so, for a person.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from taspl_core.method import checkpoints
from taspl_core.method.buffers import demo_buffer
from taspl_core.method.change_detection import ChangeDetector, Settling, log_error, residual
from taspl_core.method.dynamics import Dynamics, new_fdm
from taspl_core.method.iidm import IIDM, Action, ActionsModel, CemIIDM, CemSearch
from taspl_core.method.models import FDM, TaskPolicy, Trainer, policy_loss
from taspl_core.method.settings import AgentConfig
from taspl_core.method.stalls import StallGuard, StillWatch, stood_still
from taspl_core.method.task_spec import TaskSpec

MODES = ("explore", "teach", "execute", "relearn_dynamics")
IIDMS = ("discrete", "cem")
POLICY_FILE = "policy.pt"
DYNAMICS_FILE = "dynamics.pt"


@dataclass
class Decision:
    action: Action
    o_des: np.ndarray
    corrected: bool = False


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


def new_task_policy(spec: TaskSpec, state_scale: tuple[float, ...], cfg: AgentConfig) -> TaskPolicy:
    """A fresh pi_o for `spec` (weights from torch's generator as it stands)."""
    scale = [state_scale[i] for i in spec.observed]
    return TaskPolicy(spec.obs_dim, cfg.policy.layers, scale, spec.e_o)


def uncertainty_weight(cfg: AgentConfig, mode: str) -> float:
    """The IIDM's weight on f's spread: a bonus while f relearns, else a penalty."""
    return -cfg.disagreement_bonus if mode == "relearn_dynamics" else cfg.uncertainty_penalty


def iidm_for(
    spec: TaskSpec,
    model: ActionsModel,
    cfg: AgentConfig,
    mode: str = "teach",
    rng: np.random.Generator | None = None,
) -> IIDM:
    """The IIDM as the settings ask (search, w, null target, horizon, uncertainty weight in
    `mode`), for the agent and for the algorithms that choose actions through f beside it
    (TIPS); `rng` draws the CEM's candidates."""
    if cfg.null_target not in ("state", "steer"):
        raise ValueError(f"null_target is 'state' or 'steer', not {cfg.null_target!r}")
    check_iidm(spec, cfg)
    common = {
        "weights": iidm_weights(spec, cfg),
        "steer": cfg.null_target == "steer",
        "horizon": cfg.iidm_horizon,
        "uncertainty": uncertainty_weight(cfg, mode),
    }
    if not cfg.continuous_actions:
        return IIDM(spec, model, **common, feasible=cfg.iidm_feasible)
    if rng is None:
        raise ValueError("the CEM IIDM draws its candidates from a generator: pass rng")
    return CemIIDM(
        spec,
        model,
        CemSearch(rng),
        samples=cfg.cem_samples,
        elites=cfg.cem_elites,
        iterations=cfg.cem_iterations,
        std=cfg.cem_std,
        **common,
    )


def iidm_weights(spec: TaskSpec, cfg: AgentConfig) -> np.ndarray:
    """The IIDM's w: cfg.iidm_weights where set (one non-negative value per state dim, at
    least one positive), else the task's."""
    if not cfg.iidm_weights:
        return np.asarray(spec.weights, dtype=np.float64)
    w = np.asarray(cfg.iidm_weights, dtype=np.float64)
    if w.shape != (spec.state_dim,) or not np.all(np.isfinite(w) & (w >= 0)) or not w.any():
        raise ValueError(
            f"iidm_weights needs {spec.state_dim} non-negative values, one at least positive, "
            f"for {list(spec.state_names)}, not {list(cfg.iidm_weights)}"
        )
    return w


def check_iidm(spec: TaskSpec, cfg: AgentConfig) -> None:
    """A clear error where the IIDM asked for cannot act in `spec`'s action space."""
    if cfg.iidm not in IIDMS:
        raise ValueError(f"iidm is one of {', '.join(IIDMS)}, not {cfg.iidm!r}")
    if cfg.continuous_actions and not spec.continuous:
        raise ValueError(f"{spec.name} has discrete actions only: iidm 'cem' needs an action box")
    if not cfg.continuous_actions and spec.continuous:
        raise ValueError(
            f"{spec.name} has continuous actions ({spec.action_dim} values): set iidm 'cem'"
        )


class PilotingAgent:
    def __init__(
        self,
        spec: TaskSpec,
        policy: TaskPolicy,
        dynamics: Dynamics,
        cfg: AgentConfig,
        rng: np.random.Generator,
        mode: str = "teach",
    ) -> None:
        """`mode` is the mode to work in; with a strategy that explores first, the agent
        explores for N_e steps and then switches to it."""
        self.spec = spec
        self.cfg = cfg
        self.rng = rng
        self._versions: dict[Path, int] = {}  # save(): this agent's version in each folder
        self.policy = policy
        self.policy_trainer = Trainer(policy, cfg.policy.lr)
        self.dynamics = dynamics
        self.demos = demo_buffer(spec.obs_dim, cfg.buffer_demo)
        self.observed = np.asarray(spec.observed)
        self.e_o = np.asarray(spec.e_o)
        self.after_explore = check_mode(mode)
        self.mode = "explore" if dynamics.needs_explore else self.after_explore
        # The CEM's own draws, one stream acting and one evaluating (decide); the discrete
        # IIDM draws nothing, so its runs stay as they were.
        self._search_rng: np.random.Generator | None = None
        self._evaluation: CemSearch | None = None
        if not (math.isfinite(cfg.taut_probe) and cfg.taut_probe >= 0):
            raise ValueError(f"taut_probe is a distance of at least 0, not {cfg.taut_probe}")
        for name in ("change_still", "stall_escape"):
            if not (math.isfinite(getattr(cfg, name)) and getattr(cfg, name) >= 0):
                raise ValueError(f"{name} is at least 0 steps, not {getattr(cfg, name)}")
        if cfg.taut_probe_still < 0:
            raise ValueError(f"taut_probe_still is at least 0 ticks, not {cfg.taut_probe_still}")
        if cfg.stall_escape and cfg.continuous_actions:
            raise ValueError("stall_escape is for the discrete IIDM: set it 0 with iidm 'cem'")
        self._stalls = StallGuard(spec, cfg.stall_escape)
        self._evaluation_stalls = StallGuard(spec, cfg.stall_escape)
        """cfg.stall_escape: the agent's own decisions, and the evaluation's (decide)."""
        self._still, self._evaluation_still = StillWatch(spec), StillWatch(spec)
        """cfg.taut_probe_still: the same two streams."""
        if cfg.continuous_actions:
            acting, evaluating = rng.integers(2**63, size=2)
            self._search_rng = np.random.default_rng(acting)
            self._evaluation = CemSearch(np.random.default_rng(evaluating))
        self._taut_seen: np.ndarray | None = None
        """The largest value of each spec.taut_dims held over two states (cfg.taut_from_data):
        one outlier of the tracker's does not set it."""
        self._taut_last: np.ndarray | None = None
        self._taut_on = self.after_explore == "relearn_dynamics"
        """Whether the IIDM aims at _taut_seen: from f's first relearning on, so that what
        was taught and executed before any change is as without the setting."""
        self.iidm = self._new_iidm()
        self.steps = self.explored = self.taught = 0
        self.corrections = self.ignored_corrections = 0
        self.policy_loss = float("nan")
        self._prev: tuple[np.ndarray, Action] | None = None
        self._prev_next: tuple[int, np.ndarray] | None = None  # (f's version, prediction)
        self._owed_correction: tuple[np.ndarray, np.ndarray] | None = None
        self._owed_batch = False
        self.detector = (
            ChangeDetector.of(cfg) if cfg.detect_dynamics_change and dynamics.learns else None
        )
        self.settling: Settling | None = None
        """Set while f relearns because a change was detected: when to execute again."""
        self.changes_detected = 0
        self.notice: str | None = None
        """The last switch the agent made on its own, for a person (the caller clears it)."""

    @classmethod
    def create(
        cls,
        spec: TaskSpec,
        state_scale: tuple[float, ...],
        delta_scale: tuple[float, ...],
        cfg: AgentConfig | None = None,
        seed: int = 0,
        mode: str = "teach",
    ) -> PilotingAgent:
        """The agent of a robot: its weights and draws from `seed` alone; f learned online,
        seeded by N_e random steps first when cfg.explore_steps > 0 (the offline strategy)."""
        cfg = cfg or AgentConfig()
        with torch_seeded(seed):
            policy = new_task_policy(spec, state_scale, cfg)
        with torch_seeded(seed + 1):
            fdm = new_fdm(spec, state_scale, delta_scale, cfg)
        strategy = "offline" if cfg.explore_steps > 0 else "online"
        dynamics = Dynamics(spec, strategy, cfg, np.random.default_rng(seed), fdm)
        return cls(spec, policy, dynamics, cfg, np.random.default_rng(seed), mode)

    def _new_iidm(self) -> IIDM:
        return iidm_for(self.spec, self.dynamics.model, self.cfg, self.mode, self._search_rng)

    def taut_floor(self, mode: str, still: int = 0) -> np.ndarray | None:
        """The IIDM's floor for the taut dims in `mode` once f has relearned: the largest
        seen, probed past while f relearns (a string longer than any pull seen hangs slack
        until the tool goes further), and in execute after `still` ticks of a still puck
        (cfg.taut_probe_still, whether or not f has relearned). It only rises: a string
        shortened after a longer one was seen keeps aiming at the longer one's reach."""
        check_mode(mode)
        wait = self.cfg.taut_probe_still
        stalled = bool(wait) and mode == "execute" and still >= wait
        relearned = self._taut_on and self.cfg.taut_from_data
        if self._taut_seen is None or not (relearned or stalled):
            return None
        probe = self.cfg.taut_probe if mode == "relearn_dynamics" or stalled else 0.0
        return self._taut_seen + probe

    def _still_for(self, watch: StillWatch, s: np.ndarray) -> int:
        """The ticks the puck has stood still up to `s` in `watch`'s stream (0: not watched)."""
        return watch.see(s, self._steps()) if self.cfg.taut_probe_still else 0

    def _see_taut(self, s: np.ndarray) -> np.ndarray | None:
        """The taut dims of `s` held with the last state's (cfg.taut_from_data,
        taut_probe_still or change_taut_margin; None: none held), the largest kept."""
        cfg = self.cfg
        watched = cfg.taut_from_data or cfg.taut_probe_still or cfg.change_taut_margin
        if not (watched and self.spec.taut_dims):
            return None
        value, last = s[list(self.spec.taut_dims)], self._taut_last
        if not np.all(np.isfinite(value)):  # a lost track holds nothing
            self._taut_last = None
            return None
        self._taut_last = value
        if last is None:
            return None
        held, seen = np.minimum(value, last), self._taut_seen
        self._taut_seen = held if seen is None else np.maximum(seen, held)
        return held

    def _uncertainty(self) -> float:
        return uncertainty_weight(self.cfg, self.mode)

    @property
    def fdm(self) -> FDM | None:
        return self.dynamics.fdm

    def predict_next(self, s: np.ndarray, action: Action) -> np.ndarray | None:
        """f's next state for `action` at `s` (an ensemble's mean): what a person compares
        with the state that follows. None where the dynamics are not a learned f."""
        if self.fdm is None:
            return None
        s = np.asarray(s, dtype=float)
        if self.spec.continuous:
            every, action = self.fdm.predict_candidates(s, np.float32([action])), 0
        else:
            every = self.fdm.predict_all(s)
        return (every.mean(axis=0) if every.ndim == 3 else every)[action]

    def last_prediction(self) -> np.ndarray | None:
        """`predict_next` of the last action taken, computed once per version of f for the
        detector and a person's view alike. None before an action or where f is not learned."""
        if self._prev is None or self.fdm is None:
            return None
        version = self.dynamics.version
        if self._prev_next is None or self._prev_next[0] != version:
            self._prev_next = version, self.predict_next(*self._prev)
        return self._prev_next[1]

    @property
    def fdm_loss(self) -> float:
        return self.dynamics.loss

    def set_mode(self, mode: str) -> None:
        """Work in `mode` from now on, as asked: this ends a relearning the agent began; asked
        to leave an initial phase early, f is fitted on the random steps taken so far."""
        self.settling = None
        seeding = self.mode == "explore" and self.dynamics.needs_explore
        if seeding and mode != "explore" and len(self.dynamics.buffer) >= self.cfg.fdm.batch:
            self.dynamics.finish_explore()
        self._switch(mode)

    def _switch(self, mode: str) -> None:
        self.learn()
        if self.mode == "teach" and mode == "execute":
            self._finish_teaching()
        self.mode = check_mode(mode)
        self._taut_on = self._taut_on or mode == "relearn_dynamics"
        self.iidm.uncertainty = self._uncertainty()
        if mode != "explore":
            self.after_explore = mode
        if mode == "execute" and self.detector is not None:
            self.detector.restart()  # the baseline is the error of the f that executes now

    def _finish_teaching(self) -> None:
        """The teacher has left: f takes cfg.teach_fit_updates steps on all of E. Online, the
        last transitions, those of the taught pi_o, got the fewest steps; executing, pi_o
        leads to just those states, where f's error is the change detector's baseline."""
        if self.cfg.teach_fit_updates and self.dynamics.learns and len(self.dynamics.buffer):
            self.dynamics.fit(self.cfg.teach_fit_updates)

    def relearn(self) -> None:
        """To relearn_dynamics; with cfg.reset_dynamics_on_relearn f starts afresh, seeded
        by N_e random steps first where the strategy explores (as bench's reuse does)."""
        self.set_mode("relearn_dynamics")
        if self.cfg.reset_dynamics_on_relearn:
            self.reset_dynamics()
            if self.dynamics.needs_explore:
                self.explored, self.mode = 0, "explore"

    def reset_dynamics(self) -> None:
        """Forget f and E: learn the dynamics of a changed world from the start."""
        self.dynamics.reset()
        self.iidm = self._new_iidm()

    def decide(self, s: np.ndarray) -> Action:
        """The action pi_o and the IIDM choose for `s`, changing nothing (evaluation): as
        execute would choose it, without the bonus and the taut probe with which
        relearn_dynamics explores, probing a still puck as execute does (its own count;
        a CEM search: from the evaluation's own draws and warm start)."""
        o_des = self.policy.predict(s[self.observed])
        still = self._still_for(self._evaluation_still, s)
        weight, floor = uncertainty_weight(self.cfg, "execute"), self.taut_floor("execute", still)
        if self._evaluation is None:
            action = self._choose(s, o_des, self._evaluation_stalls, weight, floor=floor)
            if self._evaluation_stalls.tolerance:
                self._evaluation_stalls.took(s, action)
            return action
        return self.iidm(s, o_des, weight, floor=floor, search=self._evaluation)

    def _choose(self, s: np.ndarray, o_des: np.ndarray, stalls: StallGuard, *args, **kw) -> Action:
        """The IIDM's action, but not the one that left the robot standing still in `s`
        (cfg.stall_escape)."""
        exclude = stalls.excluded(s, self._steps()) if stalls.tolerance else None
        if exclude is not None:
            kw["exclude"] = exclude
        return self.iidm(s, o_des, *args, **kw)

    def _steps(self) -> np.ndarray | None:
        """The size of a step of each state dim, f's delta_scale (None: no learned f)."""
        return None if self.fdm is None else self.fdm.delta_scale.numpy().astype(np.float64)

    def propose(self, s: np.ndarray) -> Decision:
        """What the agent would do in `s`, for a teacher that judges the action before it
        corrects (TIPS-style oracles); pass it to act() with the correction."""
        o_des = self.policy.predict(np.asarray(s)[self.observed])
        floor = self.taut_floor(self.mode, self._still.ticks)
        action = self._choose(s, o_des, self._stalls, floor=floor)
        return Decision(action, o_des)

    def act(
        self, s: np.ndarray, h: np.ndarray | None = None, proposal: Decision | None = None
    ) -> Decision:
        """The action for state `s`, with the correction `h` if the teacher gave one."""
        self.learn()
        s = np.asarray(s, dtype=np.float64)
        o = s[self.observed]
        self._still_for(self._still, s)
        corrected = False
        if self.mode == "explore":
            action, o_des = self.dynamics.random_action(s), o.copy()
        elif h is not None and np.any(h) and self.mode == "teach":
            o_des = o + np.asarray(h) * self.e_o
            action = self._choose(s, o_des, self._stalls, floor=self.taut_floor(self.mode))
            self._owed_correction = (o, o_des.copy())
            self.corrections += 1
            corrected = True
        else:
            if h is not None and np.any(h):
                self.ignored_corrections += 1
            if proposal is None:
                proposal = self.propose(s)
            action, o_des = proposal.action, proposal.o_des
        self.steps += 1
        if self.mode == "teach":
            self.taught += 1
            self._owed_batch = self.taught % self.cfg.t_update == 0
        self._prev, self._prev_next = (s, action), None
        if self._stalls.tolerance:  # discrete only (refused with the CEM IIDM)
            self._stalls.took(s, action)
        return Decision(action, o_des, corrected)

    def observe(self, s_next: np.ndarray) -> None:
        """The state the last action led to: f learns from (s, a, s') as the mode allows."""
        if self._prev is None:
            return
        s_next = np.asarray(s_next, dtype=np.float64)
        held = self._see_taut(s_next)
        s, a = self._prev
        r = self._residual(s, s_next) if self._watching(s, s_next) else None
        self._prev = None
        mode = self.mode  # what the agent was doing when it took this action
        if self.mode == "explore" and self.dynamics.needs_explore:  # the initial phase
            self.dynamics.add(s, a, s_next)
            self.explored += 1
            if self.explored >= self.cfg.explore_steps:
                self.dynamics.finish_explore()
                self._switch(self.after_explore)
        elif self.mode in ("explore", "relearn_dynamics") or (
            self.mode == "teach" and self.cfg.online_fdm_in_teach
        ):
            self.dynamics.observe(s, a, s_next)
        if r is not None:
            self._watch(r, mode, held)

    def _residual(self, s: np.ndarray, s_next: np.ndarray) -> np.ndarray:
        """f's error per dim, in steps, on the last action, taken at `s`, and the s' it led
        to, before f learns from them."""
        return residual(self.spec.unwrap_next(s, s_next), self.last_prediction(), self._steps())

    def _watching(self, s: np.ndarray, s_next: np.ndarray) -> bool:
        """Whether f's error on this tick is used: by the detector in execute, unless the
        robot stood still (cfg.change_still); by the settling while a detected change is
        relearned (on ticks taken in relearn_dynamics only: not the random steps of a fresh
        f)."""
        if self.mode == "execute":
            if self.detector is None or not self.cfg.change_still:
                return self.detector is not None
            moved_to = self.spec.unwrap_next(s, s_next)
            return not stood_still(s, moved_to, self._steps(), self.cfg.change_still)
        return self.mode == "relearn_dynamics" and self.settling is not None

    def _watch(self, r: np.ndarray, mode: str, held: np.ndarray | None) -> None:
        """f's residual `r` on a tick `_watching` chose, taken in `mode`, and the taut dims'
        value `held` at its end (`_see_taut`)."""
        if mode == "execute":
            if self.detector.update(r, held):
                self.changes_detected += 1
                self.notice = f"the dynamics changed: {self._evidence()}; relearning f, pi_o kept"
                self.relearn()
                self.settling = Settling(self.cfg.settle_window, self.cfg.settle_tolerance)
        elif self.settling.update(log_error(r)):
            ticks = self.settling.ticks
            self.set_mode("execute")
            self.notice = f"f's error settled after {ticks} ticks of relearning; executing again"

    def _evidence(self) -> str:
        """What the detector saw, for a person."""
        detector = self.detector
        if detector.beyond is not None:
            names = [self.spec.state_names[i] for i in self.spec.taut_dims]
            return (
                f"{', '.join(names)} held at {np.round(detector.beyond, 3).tolist()}, more than "
                f"{self.cfg.change_taut_margin:g} past the largest before "
                f"({np.round(detector.taut_max, 3).tolist()})"
            )
        return (
            f"f's squared one-step error is {np.exp(detector.x - detector.median):.0f}x its "
            f"baseline (CUSUM {detector.statistic:.1f} > {self.cfg.change_threshold:g})"
        )

    def end_episode(self) -> None:
        """The next state is a reset, not the outcome of the last action (nor held with it)."""
        self._prev = self._taut_last = None
        self._stalls.forget()
        self._still.forget()

    def learn(self) -> None:
        """The pi_o updates owed by the last act(): the immediate update on its
        correction, then, every T steps, the batch updates."""
        if self._owed_correction is not None:
            o, o_hat = self._owed_correction
            self._owed_correction = None
            self.demos.add(o, o_hat)
            o_b, t_b = self.demos.sample(self.cfg.policy.batch - 1, self.rng)
            self._fit_policy(np.vstack([o, o_b]), np.vstack([o_hat, t_b]))
        if self._owed_batch and len(self.demos):
            for _ in range(self.cfg.policy_batch_updates):
                self.fit_policy_step()
        self._owed_batch = False

    def fit_policy_step(self) -> float:
        """One batch update of pi_o on D (the every-T-steps update of Alg. 6)."""
        return self._fit_policy(*self.demos.sample(self.cfg.policy.batch, self.rng))

    def _fit_policy(self, o: np.ndarray, o_target: np.ndarray) -> float:
        self.policy_loss = self.policy_trainer.step(policy_loss(self.policy, o, o_target))
        return self.policy_loss

    def save(self, directory: Path, which: str = "both") -> list[Path]:
        """Write policy.pt and/or dynamics.pt as links to this agent's own version of each
        (checkpoints.save_version: one version number per agent and folder, so no file of
        an earlier run, such as the one loaded, is written over; non-finite models are
        refused with a CheckpointError and the files kept)."""
        self.learn()
        directory = Path(directory).resolve()
        models = self._models(which)
        for _, model, name in models:  # every model checked before any file is written
            checkpoints.check_finite(directory / name, model)
        if directory not in self._versions:
            files = (POLICY_FILE, DYNAMICS_FILE)
            self._versions[directory] = checkpoints.claim_version(directory, files)
        version = self._versions[directory]
        names = self.spec.name, self.spec.state_names
        return [
            checkpoints.save_version(directory, name, version, model, *names)
            for _, model, name in models
        ]

    def load(self, directory: Path, which: str = "both") -> list[Path]:
        """Load checkpoints checked against this task (checkpoints.load); on any refusal,
        a CheckpointError, the current models are kept."""
        self.learn()
        directory = Path(directory)
        models, loaded = {}, []
        for kind, _, name in self._models(which):
            path = directory / name
            model, _ = checkpoints.load(path, kind, self.spec.name, **self._fits(kind))
            models[kind] = model
            loaded.append(path)
        self.adopt(models.get("policy"), models.get("fdm"))
        return loaded

    def adopt(self, policy: TaskPolicy | None = None, fdm: FDM | None = None) -> None:
        """Act with these models from now on (what `load` does once the files pass their
        checks): a new f is fitted already, so it needs no initial phase. A model that does
        not fit this task and these settings is a CheckpointError, and nothing changes."""
        for kind, model in (("policy", policy), ("fdm", fdm)):
            if model is not None:
                checkpoints.check_fits(kind, checkpoints.model_meta(model), **self._fits(kind))
        if policy is not None:
            self.policy = policy
            self.policy_trainer = Trainer(policy, self.cfg.policy.lr)
        if fdm is not None:
            self.dynamics.use(fdm)
            self.iidm = self._new_iidm()
            if self.mode == "explore" and self.after_explore != "explore":
                self._switch(self.after_explore)
            elif self.detector is not None:
                self.detector.restart()

    def _fits(self, kind: str) -> dict[str, int]:
        """The shape a `kind` model ('policy', 'fdm') must have to act in this agent."""
        if kind == "policy":
            return {"obs_dim": self.spec.obs_dim}
        return {
            "state_dim": self.spec.state_dim,
            "num_actions": self.spec.num_actions,
            "action_dim": self.spec.action_dim,
            # an f of another size would drop the IIDM's uncertainty weight unannounced
            "members": self.cfg.fdm_ensemble,
        }

    def _models(self, which: str) -> list[tuple[str, object, str]]:
        choices = {
            "policy": [("policy", self.policy, POLICY_FILE)],
            "dynamics": [("fdm", self.dynamics.fdm, DYNAMICS_FILE)],
        }
        choices["both"] = choices["policy"] + choices["dynamics"]
        if which not in choices:
            raise ValueError(f"unknown model {which!r}; valid: {', '.join(choices)}")
        return choices[which]
