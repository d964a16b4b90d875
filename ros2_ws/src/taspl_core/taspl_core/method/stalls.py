"""A robot that stands still: no state dim moved on a tick (beyond the thesis).

f is wrong, or the IIDM's choice leads nowhere, where the world ignores an action
(the tool held at the edge of where it can go, a string hanging slack): the
argmin then picks the same action from the same state for good. Two settings
use the test: the change detector skips such ticks (`change_still`: they
repeat one observation), and `StallGuard` (`stall_escape`) keeps the IIDM from
repeating, from the state it stood still in, the action that left it there.
`StillWatch` counts the ticks the task's observed dims alone have stood still
(the puck, while the tool moves about it): `taut_probe_still`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.method.task_spec import TaskSpec


def stood_still(
    s: np.ndarray, s_next: np.ndarray, delta_scale: np.ndarray, tolerance: float
) -> bool:
    """Whether no state dim moved more than `tolerance` of its step (s_next unwrapped)."""
    moved = np.abs(np.asarray(s_next, dtype=np.float64) - s)
    return bool(np.all(moved <= tolerance * delta_scale))


@dataclass
class StallGuard:
    """Remembers the last discrete decision; the action to leave out of the next one if
    the state has not moved since (`tolerance` steps; 0: never). One per stream of
    decisions: the agent's own, and the evaluation's (`PilotingAgent.decide`)."""

    spec: TaskSpec
    tolerance: float
    _last: tuple[np.ndarray, int] | None = None

    def excluded(self, s: np.ndarray, delta_scale: np.ndarray | None) -> int | None:
        """The action that left the robot standing still in `s` (states compared in steps
        of `delta_scale`; None: no learned f to give them), or None."""
        if not self.tolerance or self._last is None or delta_scale is None:
            return None
        last_s, action = self._last
        moved_to = self.spec.unwrap_next(last_s, np.asarray(s, dtype=np.float64))
        return action if stood_still(last_s, moved_to, delta_scale, self.tolerance) else None

    def took(self, s: np.ndarray, action: int) -> None:
        self._last = (np.array(s, dtype=np.float64), action)

    def forget(self) -> None:
        """An episode ended: the next state is a reset, not the outcome of the last action."""
        self._last = None


STILL_STEPS = 0.5
"""The observed dims stand still while each stays within half its step of where it was: a
pulled puck moves a step or more a tick, a resting one not at all."""


@dataclass
class StillWatch:
    """How many ticks in a row the task's observed dims (the puck) have stood still, whatever
    the tool did: a string hanging slack pulls nothing, though f may say it does
    (`taut_probe_still`). One per stream of decisions, as StallGuard."""

    spec: TaskSpec
    ticks: int = 0
    _anchor: np.ndarray | None = None

    def see(self, s: np.ndarray, delta_scale: np.ndarray | None) -> int:
        """Count `s` (states compared in steps of `delta_scale`; None: no learned f, no
        count); the ticks the observed dims have stood still up to it."""
        s = np.asarray(s, dtype=np.float64)
        if self._anchor is not None and delta_scale is not None:
            o = list(self.spec.observed)
            moved_to = self.spec.unwrap_next(self._anchor, s)
            if stood_still(self._anchor[o], moved_to[o], delta_scale[o], STILL_STEPS):
                self.ticks += 1
                return self.ticks
        self._anchor, self.ticks = s.copy(), 0
        return 0

    def forget(self) -> None:
        """An episode ended: the next state is a reset."""
        self._anchor, self.ticks = None, 0
