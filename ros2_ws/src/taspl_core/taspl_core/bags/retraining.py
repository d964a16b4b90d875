"""Retraining from recorded bags: D and E rebuilt from the topics, models fitted again.

A teaching run's bag holds everything PILOTING learned from:
- D, pairs (o, o_hat = o + h * e_o): each nonzero correction the learner
  applied (/taspl/correction_applied, stamped like the state it corrected)
  with the TaskState of that stamp;
- E, triplets (s, a, s'): each StepCommand (stamped like its state), that
  state, and the next state of the same episode. Episodes are told apart by
  the LearnerStatus the learner sends with each step, stamped like its state
  (the first status of a stamp counts: one a service sent later, stamped by a
  lagging clock, does not relabel it). A next state without a step of its own
  is the state the episode ended at where the status between episodes says so
  (stamped like that state; by learners before that, by the clock, so like it
  or like the last step's). A lockstep bag so gives every step, whenever its
  messages arrived; a bag from before LearnerStatus had `episode_step` pairs
  a step with any next state that has no step.
  For an f over the task's continuous steps a is the box action of the step's
  delta, so a bag of discrete steps serves it too; a bag of continuous steps
  cannot be indexed for a discrete f, and is refused.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from taspl_core.bags.bag_io import bag_topics, read_messages
from taspl_core.method.agent import PilotingAgent

STATE = "/taspl/state"
STEP = "/taspl/step"
APPLIED = "/taspl/correction_applied"
STATUS = "/taspl/status"
NEEDED = {"policy": (STATE, APPLIED), "dynamics": (STATE, STEP, STATUS)}


@dataclass
class BagData:
    pairs: tuple[np.ndarray, np.ndarray]
    triplets: tuple[np.ndarray, np.ndarray, np.ndarray]
    refused: str = ""
    """Why the bags' steps are no actions of the agent ('' if they are): f cannot be
    retrained from them (pi_o still can)."""


def check_topics(bags: Iterable[Path], which: str) -> None:
    """Raise ValueError naming each needed topic a bag lacks."""
    needed = NEEDED["policy"] + NEEDED["dynamics"] if which == "both" else NEEDED[which]
    for bag in bags:
        missing = sorted(set(needed) - set(bag_topics(bag)))
        if missing:
            raise ValueError(f"{bag} lacks {', '.join(missing)}, needed to retrain {which}")


def _key(header) -> tuple[int, int]:
    return (header.stamp.sec, header.stamp.nanosec)


def extract(
    bags: Iterable[Path],
    agent: PilotingAgent,
    typestore,
    step_action: Callable[[int, np.ndarray], int | np.ndarray] | None = None,
) -> BagData:
    """D and E of the agent's task from the bags, checked against its TaskSpec. Each step's
    action is `step_action(index, delta)` (robot.steps.checked_action: the index, or a
    continuous agent's box action of the delta, so a bag of discrete steps serves it too),
    or without it the index, which must be one of the task's. Steps that are no actions
    leave E empty and say why in `refused`."""
    spec = agent.spec
    if spec.continuous and step_action is None:
        raise ValueError(f"{spec.name}: a continuous agent's actions need the step_action")
    observed = np.asarray(spec.observed)
    e_o = np.asarray(spec.e_o)
    o_list, o_hat_list, s_list, a_list, s2_list = [], [], [], [], []
    refused = ""
    for bag in bags:
        states: dict[tuple[int, int], np.ndarray] = {}
        episode_of: dict[tuple[int, int], int] = {}
        ended: dict[tuple[int, int], int] = {}  # the episode that ended at or after a stamp
        legacy = False  # statuses without episode_step, which cannot tell these apart
        actions: dict[tuple[int, int], int | np.ndarray] = {}
        applied: dict[tuple[int, int], np.ndarray] = {}
        for topic, _, msg in read_messages([bag], [STATE, STEP, APPLIED, STATUS], typestore):
            key = _key(msg.header)
            if topic == STATE:
                s = np.asarray(msg.s, dtype=float)
                if s.shape == (spec.state_dim,) and np.all(np.isfinite(s)):
                    states[key] = s
            elif topic == STEP:
                try:
                    actions[key] = _action(msg, spec, step_action)
                except ValueError as err:
                    refused = refused or f"{bag}: {err}"
            elif topic == APPLIED:
                applied[key] = np.asarray(msg.h, dtype=float)
            elif not hasattr(msg, "episode_step") or msg.episode_step > 0:
                legacy = legacy or not hasattr(msg, "episode_step")
                episode_of.setdefault(key, int(msg.episode))
            else:  # between episodes: its number is already the next one's
                ended[key] = int(msg.episode) - 1
        for key, h in applied.items():
            if key in states and h.shape == e_o.shape and h.any():
                o = states[key][observed]
                o_list.append(o)
                o_hat_list.append(o + h * e_o)
        for key, nxt in _transitions(sorted(states), actions, episode_of, ended, legacy):
            s_list.append(states[key])
            a_list.append(actions[key])
            s2_list.append(states[nxt])
    if refused:
        s_list, a_list, s2_list = [], [], []
    return BagData(
        (_stack(o_list, spec.obs_dim), _stack(o_hat_list, spec.obs_dim)),
        (
            _stack(s_list, spec.state_dim),
            _stack(a_list, spec.action_dim) if spec.continuous else np.asarray(a_list, np.int64),
            _stack(s2_list, spec.state_dim),
        ),
        refused,
    )


def _transitions(
    ordered: list[tuple[int, int]],
    actions: dict,
    episode_of: dict[tuple[int, int], int],
    ended: dict[tuple[int, int], int],
    legacy: bool,
) -> Iterator[tuple[tuple[int, int], tuple[int, int]]]:
    """(stamp of s, stamp of s') of each step whose next state is of its episode."""
    for key, nxt in itertools.pairwise(ordered):
        episode = episode_of.get(key)
        if key not in actions or episode is None:
            continue
        if nxt in actions:
            same = episode_of.get(nxt) == episode
        else:  # the episode's last state, if the status between episodes says so
            same = legacy or episode in (ended.get(nxt), ended.get(key))
        if same:
            yield key, nxt


def _action(msg, spec, step_action: Callable[[int, np.ndarray], int | np.ndarray] | None):
    """A StepCommand as the agent's action; ValueError where it is none."""
    if step_action is not None:
        return step_action(int(msg.action), np.array([msg.delta.x, msg.delta.y, msg.delta.z]))
    if not 0 <= msg.action < spec.num_actions:
        raise ValueError(
            f"a step's action {msg.action} is none of {spec.name}'s {spec.num_actions} "
            "(continuous steps? retrain f with --iidm cem, or pi_o alone with --which policy)"
        )
    return int(msg.action)


def _stack(rows: list[np.ndarray], dim: int) -> np.ndarray:
    return np.stack(rows) if rows else np.zeros((0, dim))


def retrain(
    agent: PilotingAgent,
    data: BagData,
    which: str,
    policy_updates: int,
    fdm_updates: int,
    progress: bool = True,
) -> dict[str, float]:
    """Fill the agent's D and/or E from `data` and fit the models on them; a model that cannot
    be fitted is refused before either is touched."""
    result: dict[str, float] = {}
    o, o_hat = data.pairs
    s, a, s2 = data.triplets
    if which in ("dynamics", "both") and data.refused:
        raise ValueError(data.refused)
    if which in ("dynamics", "both") and not len(s):
        raise ValueError("the bags hold no (s, a, s') transitions: nothing to learn f from")
    if which in ("policy", "both") and not len(o):
        raise ValueError("the bags hold no applied corrections: nothing to learn pi_o from")
    if which in ("policy", "both"):
        for row in zip(o, o_hat, strict=True):
            agent.demos.add(*row)
        for _ in tqdm(range(policy_updates), desc="pi_o", unit="update", disable=not progress):
            agent.fit_policy_step()
        result |= {"pairs": len(o), "policy_loss": agent.policy_loss}
    if which in ("dynamics", "both"):
        for row in zip(s, a, s2, strict=True):
            agent.dynamics.add(*row)
        for _ in tqdm(range(fdm_updates), desc="f", unit="update", disable=not progress):
            agent.dynamics.fit(1)
        result |= {"triplets": len(s), "fdm_loss": agent.fdm_loss}
    return result
