"""The learner node's logic without ROS: its settings, input checks, stamp pairing, episodes.

The node (nodes/learner.py) is parameters, topics and callbacks; what it
decides lives here and is tested without DDS: which TaskState and Correction
are valid for the task, which correction belongs to which state, when an
episode ends and what is logged and saved then.
"""

from __future__ import annotations

from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from taspl_core.method.agent import MODES, Decision, PilotingAgent, check_mode
from taspl_core.method.episodes import Episode, EpisodeLog, EpisodeRecord
from taspl_core.method.settings import AgentConfig, from_flat, setting, setting_names
from taspl_core.method.task_spec import TaskSpec

MAX_PENDING_CORRECTIONS = 200


@dataclass(frozen=True, kw_only=True)
class LearnerSettings:
    """The learner node's own parameters (the learning ones are AgentConfig's)."""

    task: str = setting("car_balance", "the task (a taspl_core.tasks plugin)")
    variant: str = setting("nominal", "the task variant the robot is in (n(s) may use it)")
    state_scale: tuple[float, ...] = setting((1.0,), "per state dim: inputs are s / state_scale")
    delta_scale: tuple[float, ...] = setting((1.0,), "per state dim: f predicts ds / delta_scale")
    mode: str = setting(
        "teach", f"the mode to work in, after the explore phase if any: {', '.join(MODES)}"
    )
    lockstep: bool = setting(True, "the simulator advances one control period per command")
    wait_for_teacher: bool = setting(False, "lockstep: wait for the Correction of each state")
    wait_for_recorder: bool = setting(
        False, "lockstep: start only once a recorder reads this node's topics (none is lost)"
    )
    teacher_timeout: float = setting(0.5, "seconds to wait for that Correction before acting")
    correction_max_periods: float = setting(
        1.5,
        "without wait_for_teacher: control periods a correction stays fresh; over 1, as a "
        "teacher's correction, sent with one state, applies at the next, which may come late",
    )
    control_rate: float = setting(20.0, "Hz; sets the steps per episode")
    episode_seconds: float = setting(0.0, "episode length in seconds (0: the task's own)")
    max_episodes: int = setting(0, "stop the node after this many episodes (0: never)")
    seed: int = setting(0, "seeds the agent and the simulator resets")
    checkpoint_dir: str = setting("checkpoints", "folder of policy.pt, dynamics.pt, episodes.csv")
    load: bool = setting(False, "load the models from checkpoint_dir at start")
    load_which: str = setting("both", "which models to load: policy, dynamics or both")
    reset_service: str = setting("/sim/reset", "ResetEpisode service of the simulator ('': none)")
    step_reader: str = setting(
        "cartesian_controller",
        "lockstep: the node that must read /taspl/step before the first episode (a viewer"
        " or an echo of the topic does not count)",
    )
    feedback_window: int = setting(
        50, "ticks over which LearnerStatus.recent_feedback_rate counts corrections"
    )


def stamp_key(stamp: Any) -> tuple[int, int]:
    """A builtin_interfaces/Time as an ordered, hashable key."""
    return (stamp.sec, stamp.nanosec)


def per_dim(spec: TaskSpec, name: str, values: Any) -> tuple[float, ...]:
    """A per-state-dim setting, checked: one positive value per dim of s."""
    out = tuple(float(v) for v in values)
    if len(out) != spec.state_dim or not all(v > 0 for v in out):
        raise ValueError(
            f"{name} needs {spec.state_dim} positive values for {list(spec.state_names)}, "
            f"got {list(out)} (the task's config/learner_{spec.name}.yaml has them)"
        )
    return out


def agent_from_parameters(
    spec: TaskSpec, params: dict[str, Any], seed: int = 0, mode: str = "teach"
) -> PilotingAgent:
    """The learner's agent from its flat parameters (the node's own, or its YAML files'
    for code that learns as the node does); a name that is no setting is refused."""
    known = setting_names(LearnerSettings(), AgentConfig()) | {"use_sim_time"}
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"unknown learner settings {unknown}; valid: {', '.join(sorted(known))}")
    scales = [per_dim(spec, k, params.get(k, ())) for k in ("state_scale", "delta_scale")]
    return PilotingAgent.create(spec, *scales, from_flat(AgentConfig(), params), seed, mode)


def state_error(spec: TaskSpec, s: np.ndarray, names: list[str], observed: list[int]) -> str:
    """Why a TaskState does not fit the task ('' if it does)."""
    if s.shape != (spec.state_dim,):
        return f"TaskState with {s.size} values; {spec.name} has {spec.state_dim}"
    if not np.all(np.isfinite(s)):
        return "TaskState with NaN/inf"
    if names and list(names) != list(spec.state_names):
        return f"TaskState named {list(names)}; expected {list(spec.state_names)}"
    if len(observed) and tuple(observed) != spec.observed:
        return f"TaskState observing {list(observed)}; expected {list(spec.observed)}"
    return ""


def correction_error(spec: TaskSpec, h: np.ndarray, source: str) -> str:
    """Why a Correction does not fit the task ('' if it does)."""
    if h.shape != (spec.obs_dim,) or not np.all(np.isin(h, (-1, 0, 1))):
        return f"Correction h={list(h)} from {source!r}: needs {spec.obs_dim} values in -1, 0, +1"
    return ""


class LockstepPairing:
    """Lockstep: each state is acted on with the teacher's correction stamped like it,
    whichever of the two arrives first (corrections kept bounded, the oldest dropped)."""

    def __init__(self, capacity: int = MAX_PENDING_CORRECTIONS) -> None:
        self.capacity = capacity
        self._corrections: OrderedDict[tuple[int, int], Any] = OrderedDict()
        self._pending: tuple[tuple[int, int], Any] | None = None

    def state(self, stamp: tuple[int, int], state: Any) -> tuple[Any, Any] | None:
        """(state, correction) to act on now, or None: the state waits (the newest only)."""
        if stamp in self._corrections:
            self._pending = None
            return state, self._corrections.pop(stamp)
        self._pending = (stamp, state)
        return None

    def correction(self, stamp: tuple[int, int], correction: Any) -> tuple[Any, Any] | None:
        """(state, correction) if the state of this stamp was waiting, else None (kept)."""
        if self._pending is not None and self._pending[0] == stamp:
            state, self._pending = self._pending[1], None
            return state, correction
        self._corrections[stamp] = correction
        while len(self._corrections) > self.capacity:
            self._corrections.popitem(last=False)
        return None

    def give_up(self) -> Any:
        """The waiting state, to act on without a correction (the teacher is late)."""
        pending, self._pending = self._pending, None
        return None if pending is None else pending[1]

    @property
    def waiting(self) -> bool:
        """A state waits for its correction."""
        return self._pending is not None


RECORDER = "recorder"
"""The recorder's node name, as bringup and the launch file start it."""


def missing_peers(
    cfg: LearnerSettings,
    readers: Callable[[str], list[Any]],
    recorded: list[str],
    teachers: int,
) -> list[str]:
    """Lockstep start-up: who must still match before the first episode, so that no step
    is lost. `readers(topic)`: its subscriptions' endpoint infos (rclpy's
    get_subscriptions_info_by_topic), judged by node name: another reader of /taspl/step,
    a viewer, must not start the loop before the controller is there; `recorded`: the
    learner's other topics, which the recorder must read where it is waited for."""

    def names(topic: str) -> set[str]:
        return {info.node_name for info in readers(topic)}

    missing = []
    needed = [cfg.step_reader] + [RECORDER] * cfg.wait_for_recorder
    if lacking := [name for name in needed if name not in names("/taspl/step")]:
        missing.append(f"{' and '.join(lacking)} reading /taspl/step")
    if cfg.wait_for_recorder:
        missing += [f"the recorder reading {t}" for t in recorded if RECORDER not in names(t)]
    if cfg.wait_for_teacher and teachers == 0:
        missing.append("a teacher writing /taspl/correction")
    return missing


class EpisodeGate:
    """Which states start or belong to the running episode: none while a reset is under
    way (the newest one is held: it may have raced ahead of the reset's reply), none
    stamped before the reset's state."""

    def __init__(self) -> None:
        self.resetting = False
        self._held: Any = None
        self._start = (0, 0)

    def close(self) -> None:
        """A reset is under way."""
        self.resetting, self._held = True, None

    def admit(self, stamp: tuple[int, int], state: Any) -> bool:
        if self.resetting:
            self._held = state
            return False
        return stamp >= self._start

    def open(self, stamp: tuple[int, int]) -> Any:
        """The episode starts at `stamp`; the held state to act on, if one came."""
        self.resetting, self._start = False, stamp
        held, self._held = self._held, None
        return held


class FreshCorrection:
    """Real time: the newest nonzero correction, used once if no older than `max_age` s."""

    def __init__(self, max_age: float) -> None:
        self.max_age = max_age
        self._held: tuple[Any, float] | None = None

    def offer(self, correction: Any, now: float) -> None:
        self._held = (correction, now)

    def take(self, now: float) -> Any:
        held, self._held = self._held, None
        return held[0] if held is not None and now - held[1] <= self.max_age else None


class CorrectionMatch:
    """The correction each state is acted on with: the teacher's stamped like it (lockstep
    with wait_for_teacher), else the freshest nonzero one (FreshCorrection)."""

    def __init__(self, cfg: LearnerSettings) -> None:
        if not cfg.control_rate > 0:
            raise ValueError(f"control_rate must be positive (Hz), not {cfg.control_rate}")
        if not cfg.wait_for_teacher and cfg.correction_max_periods <= 1:
            raise ValueError(
                f"correction_max_periods must be over 1, not {cfg.correction_max_periods}: a "
                "teacher's correction, sent with one state, applies at the next, a period later"
            )
        self.wait = cfg.wait_for_teacher
        self.stamped = LockstepPairing()
        self.fresh = FreshCorrection(cfg.correction_max_periods / cfg.control_rate)

    def correction(
        self, stamp: tuple[int, int], correction: Any, nonzero: bool, now: float
    ) -> tuple[Any, Any] | None:
        """(state, correction) to act on now, or None."""
        if self.wait:
            return self.stamped.correction(stamp, correction)
        if nonzero:
            self.fresh.offer(correction, now)
        return None

    def state(self, stamp: tuple[int, int], state: Any, now: float) -> tuple[Any, Any] | None:
        """(state, correction or None) to act on now, or None: wait for the teacher."""
        if self.wait:
            return self.stamped.state(stamp, state)
        return state, self.fresh.take(now)

    def give_up(self) -> Any:
        """The state waiting for its correction, to act on without one."""
        return self.stamped.give_up()


class LearnerSession:
    """Episodes of the agent on a live robot: a tick per state, log and save at each end."""

    def __init__(
        self, agent: PilotingAgent, task: Any, cfg: LearnerSettings, log: Any = None
    ) -> None:
        """`log(line)` hears what a person should know (exploration ending)."""
        if cfg.feedback_window < 1:
            raise ValueError(f"feedback_window must be 1 or more ticks, not {cfg.feedback_window}")
        self.log_line = log or (lambda line: None)
        self.agent = agent
        self.task = task
        self.cfg = cfg
        self.checkpoint_dir = Path(cfg.checkpoint_dir)
        self.log = EpisodeLog(self.checkpoint_dir / "episodes.csv")
        seconds = cfg.episode_seconds or task.episode_seconds
        self.max_steps = max(1, round(seconds * cfg.control_rate))
        self.number = 0
        self.episode: Episode | None = None
        self.paused = False
        self._held: tuple[Any, Any] | None = None
        self.end_requested = False
        self._recent: deque[bool] = deque(maxlen=cfg.feedback_window)
        self._next: np.ndarray | None = None
        self._decided = False
        self.predicted: np.ndarray | None = None
        """f's prediction, made at the episode's previous tick, of the state just ticked."""
        self.last_path: np.ndarray | None = None
        """o over the episode that ended last, (T, obs_dim): its path, for a viewer."""

    def tick(self, s: np.ndarray, h: np.ndarray | None) -> Decision | None:
        """The decision for state `s`; None when the episode ends at `s` (call end())."""
        exploring = self.agent.mode == "explore"
        self.agent.observe(s)
        if exploring and self.agent.mode != "explore":
            self.log_line(
                f"explored {self.agent.explored} steps (f loss {self.agent.fdm_loss:.4g}); "
                f"now {self.agent.mode}"
            )
        if self.episode is None:
            metric = getattr(self.task, "episode_metric", None)
            self.episode = Episode(
                self.number, self.agent.mode, self.max_steps, self.task.reward,
                self.task.success, metric,
            )  # fmt: skip
        self.predicted, self._next = self._next, None
        if self.episode.observe(s) or self.end_requested:
            return None
        decision = self.agent.act(s, h)
        self.episode.act(s, decision.corrected)
        self._recent.append(decision.corrected)
        self._decided = True
        return decision

    def foresee(self) -> None:
        """f's prediction of the state the action just decided leads to, the next tick's
        `predicted`. Call it once the action is sent: it is not on the robot's path."""
        if self._decided:
            self._next = self.agent.last_prediction()
            self._decided = False

    def end(self) -> EpisodeRecord:
        """Close the episode: log it, save the models, count it."""
        record = self.episode.record()
        if self.episode.observations:
            observed = list(self.agent.spec.observed)
            self.last_path = np.stack(self.episode.observations)[:, observed]
        self.log.append(record)
        self.agent.end_episode()
        self.end_requested = False
        ok, message = save_models(self.agent, self.checkpoint_dir, "both")
        if not ok:
            self.log_line(message)
        self.episode = None
        self._next, self._decided = None, False  # a new episode starts from a reset, not from f
        self.number += 1
        return record

    def describe(self, lockstep: bool) -> list[str]:
        """What the session will do, for the start-up log: the last line warns when
        max_episodes (which counts exploration's episodes too) ends before the mode runs."""
        agent, cfg = self.agent, self.cfg
        explore = agent.cfg.explore_steps if agent.mode == "explore" else 0
        explore_episodes = -(-explore // self.max_steps)
        plan = f"mode {agent.mode}"
        if explore:
            plan += f" for {explore} steps ({explore_episodes} episodes), then {cfg.mode}"
        if cfg.max_episodes:
            plan += f"; {cfg.max_episodes} episodes in all, exploration's included"
        lines = [
            f"learner ready: task {agent.spec.name}, {plan}, "
            f"{'lockstep' if lockstep else 'real time'}"
        ]
        if cfg.max_episodes and explore and cfg.max_episodes <= explore_episodes:
            lines.append(
                f"max_episodes {cfg.max_episodes} ends within exploration: no {cfg.mode} "
                f"episode will run (give at least {explore_episodes + 1})"
            )
        return lines

    @property
    def finished(self) -> bool:
        return bool(self.cfg.max_episodes) and self.number >= self.cfg.max_episodes

    def set_mode(self, mode: str) -> tuple[bool, str]:
        """The ~/set_mode service: (success, message)."""
        try:
            check_mode(mode)
        except ValueError as exc:
            return False, str(exc)
        if mode == "relearn_dynamics":
            self.agent.relearn()
        else:
            self.agent.set_mode(mode)
        return True, f"mode {mode}"

    def pause(self, paused: bool) -> tuple[bool, str]:
        """The ~/pause service: while paused no state is acted on (`hold` keeps the last)."""
        if paused == self.paused:
            return True, f"already {'paused' if paused else 'running'}"
        self.paused = paused
        return True, "paused" if paused else "resumed"

    def request_end(self) -> tuple[bool, str]:
        """The ~/end_episode service: the episode ends at the next state, as by time (a step
        already sent lands in this episode, never in the next)."""
        if self.episode is None:
            return False, "no episode is running"
        self.end_requested = True
        return True, f"episode {self.number} ends at the next state"

    @property
    def holding(self) -> bool:
        """A state arrived while paused and waits for the resume."""
        return self._held is not None

    def hold(self, state: Any, correction: Any) -> None:
        """Keep the (state, correction) that arrived while paused, the newest only."""
        self._held = (state, correction)

    def release(self, lockstep: bool) -> tuple[Any, Any] | None:
        """On resume, the held pair to act on: in lockstep the world waits for it; in real
        time it is stale and the next state, a period away, is acted on instead."""
        held, self._held = self._held, None
        return held if lockstep else None

    def status(self, rejected: int) -> dict[str, Any]:
        """The fields of LearnerStatus."""
        ep = self.episode
        return {
            "mode": self.agent.mode,
            "episode": self.number,
            "step": self.agent.steps,
            "episode_return": ep.episode_return if ep else 0.0,
            "feedback_rate": ep.feedback_rate if ep else 0.0,
            "recent_feedback_rate": float(np.mean(self._recent)) if self._recent else 0.0,
            "fdm_loss": self.agent.fdm_loss,
            "policy_loss": self.agent.policy_loss,
            "rejected": rejected,
            "episode_step": ep.steps if ep else 0,
            "episode_corrections": ep.corrections if ep else 0,
            "paused": self.paused,
        }


def save_models(agent: PilotingAgent, where: Path, which: str) -> tuple[bool, str]:
    """The ~/save_models service: (success, message)."""
    try:
        paths = agent.save(where, which or "both")
    except (OSError, ValueError) as exc:  # CheckpointError: non-finite models, files kept
        return False, f"save failed, the files kept as they were: {exc}"
    return True, "saved " + ", ".join(str(x) for x in paths)


def load_models(agent: PilotingAgent, where: Path, which: str) -> tuple[bool, str]:
    """The ~/load_models service: (success, message); on failure the models are kept."""
    try:
        paths = agent.load(where, which or "both")
    except (OSError, ValueError) as exc:  # CheckpointError: one line naming the file
        return False, f"load refused, current models kept: {exc}"
    return True, "loaded " + ", ".join(str(x) for x in paths)


def summary(record: EpisodeRecord) -> str:
    return (
        f"episode {record.episode} ({record.mode}): return {record.episode_return:.1f}, "
        f"{record.steps} steps, feedback rate {record.feedback_rate:.3f}"
        f"{', goal reached' if record.success else ''}"
    )
