"""Noticing that the dynamics changed, from f's own one-step error (beyond the thesis).

The method's premise is that when the world changes only f must change; so the
agent can watch f. Each executed tick gives f's normalised error on the live
transition,

    x = log( mean_i ((s'_i - f(s, a)_i) / delta_scale_i)^2 )

(delta_scale is the size of a step f was built for, so every dim counts alike;
the log makes the error's spread about the same at every scale; with `per_dim`
each dim is in units of its own error's size over the warm-up instead). The first
`warmup` ticks give f's baseline, the median and the MAD of x (robust to a few
odd ticks). After them a one-sided CUSUM (Page 1954) adds up the standardised
excess, g = max(0, g + min(z, clip) - drift) with z = (x - median) / sd; g
above `threshold` is a change. `drift` is the smallest rise, in baseline sds,
worth reporting; `threshold` sets how much evidence that takes (with drift 0.5,
threshold 20 and z clipped at 3, a rise of 3 sds or more is reported after 9
ticks, one of 1.5 sds after 21; the puck's nominal error comes in bursts of a few
ticks as its string goes taut, which the clip keeps short of it: docs/benchmarks.md).

A task's taut dims (`TaskSpec.taut_dims`, the puck's string: d <= its reach) give a
second, direct sign: with `taut_margin` a taut dim held further past the largest value
of the warm-up than the margin is a change at once, whatever f's error says. A string
cannot be longer than it is; a tool seen further from the puck shows one that is.

While f relearns, `Settling` watches x in steps (per dim or not) in windows of `window` ticks
and says settled when a window's mean no longer improves on the previous
window's by `settle_tolerance`: f has learned what it can from what it sees.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from taspl_core.method.settings import AgentConfig

MAD_TO_SD = 1.4826
"""The MAD of a normal sample times this estimates its standard deviation."""
MIN_SD = 0.05
"""Floor of the baseline sd (in log error): a near-constant warm-up makes no hair trigger."""


MIN_DIM_SCALE = 0.01
"""Floor of a dim's own error size (in its steps) with per_dim: f's precision on a dim it
predicts almost exactly (a puck at rest) is not a hair trigger."""


def residual(s_next: np.ndarray, predicted: np.ndarray, delta_scale: np.ndarray) -> np.ndarray:
    """f's error on each state dim, in units of that dim's step."""
    return (np.asarray(s_next, dtype=np.float64) - predicted) / delta_scale


def log_error(r: np.ndarray) -> float:
    """x: the log of the mean squared residual over the state dims."""
    return float(np.log(np.mean(r * r) + 1e-12))


@dataclass
class ChangeDetector:
    """A one-sided CUSUM on x against the baseline of its first `warmup` values."""

    warmup: int
    drift: float
    threshold: float
    clip: float = 3.0
    """z is clipped here: one wild tick (a collision, a lost marker) is not a change."""
    per_dim: bool = False
    """Each dim's residual in units of its own size over the warm-up (the root of its median
    square), not of its step: a dim f predicts closely (the car's beam angle) is not drowned
    by one it predicts loosely (the car's position)."""

    taut_margin: float = 0.0
    """How far past the warm-up's largest a taut dim may be held (its units) before that alone
    is a change; 0: not watched."""

    @classmethod
    def of(cls, cfg: AgentConfig) -> ChangeDetector:
        """The detector the settings ask for (AgentConfig's change_*)."""
        return cls(
            warmup=cfg.change_warmup,
            drift=cfg.change_drift,
            threshold=cfg.change_threshold,
            clip=cfg.change_clip,
            per_dim=cfg.change_per_dim,
            taut_margin=cfg.change_taut_margin,
        )

    def __post_init__(self) -> None:
        if self.warmup < 10:
            raise ValueError(f"change_warmup is at least 10 ticks, not {self.warmup}")
        if self.drift < 0 or self.threshold <= 0:
            raise ValueError(
                f"change_drift >= 0 and change_threshold > 0, not {self.drift}, {self.threshold}"
            )
        if not (np.isfinite(self.taut_margin) and self.taut_margin >= 0):
            raise ValueError(f"change_taut_margin is at least 0, not {self.taut_margin}")
        if not self.clip > self.drift:
            raise ValueError(
                f"change_clip must exceed change_drift ({self.drift}), or no evidence adds up: "
                f"not {self.clip}"
            )
        self.restart()

    def restart(self) -> None:
        """Forget the baseline: the next `warmup` values set a new one (f changed)."""
        self._warm: list[np.ndarray] = []
        self.scale: np.ndarray | None = None
        self.median = self.sd = self.x = float("nan")
        self.statistic = 0.0
        self.ticks = 0
        self.taut_max: np.ndarray | None = None
        """The largest held value of each taut dim over the warm-up."""
        self.beyond: np.ndarray | None = None
        """The taut dims' held values that were a change (None: f's error was)."""

    @property
    def armed(self) -> bool:
        return len(self._warm) >= self.warmup

    def _arm(self, warm: np.ndarray) -> None:
        """The baseline from the warm-up's residuals: each dim's size, then x's median and
        MAD (robust to a few odd ticks)."""
        if self.per_dim:
            self.scale = np.maximum(np.sqrt(np.median(warm * warm, axis=0)), MIN_DIM_SCALE)
        else:
            self.scale = np.ones(warm.shape[1])
        xs = np.array([log_error(r / self.scale) for r in warm])  # as update() takes x
        self.median = float(np.median(xs))
        self.sd = max(MAD_TO_SD * float(np.median(np.abs(xs - self.median))), MIN_SD)

    def update(self, r: np.ndarray, taut: np.ndarray | None = None) -> bool:
        """Add f's residual of one tick (`residual`) and the taut dims' value held at its
        end (None: none held); True when the change is detected (the caller restarts).
        Its x is kept in `self.x`."""
        self.ticks += 1
        r = np.asarray(r, dtype=np.float64)
        if r.ndim != 1 or (self._warm and r.shape != self._warm[0].shape):
            raise ValueError(f"a residual is one value per state dim, not shape {r.shape}")
        if not self.armed:
            self._warm.append(r)
            if self.taut_margin and taut is not None:
                seen = self.taut_max
                self.taut_max = taut.copy() if seen is None else np.maximum(seen, taut)
            if self.armed:
                self._arm(np.vstack(self._warm))
            return False
        self.x = x = log_error(r / self.scale)
        z = min((x - self.median) / self.sd, self.clip)
        self.statistic = max(0.0, self.statistic + z - self.drift)
        seen = self.taut_max
        if seen is not None and taut is not None and np.any(taut > seen + self.taut_margin):
            self.beyond = taut.copy()
            return True
        return self.statistic > self.threshold


@dataclass
class Settling:
    """Whether f's error has stopped falling while it relearns."""

    window: int
    tolerance: float
    """A window's mean x must beat the previous window's by this much (log units) to go on."""

    def __post_init__(self) -> None:
        if self.window < 1:
            raise ValueError(f"settle_window is at least 1 tick, not {self.window}")
        self._current: deque[float] = deque(maxlen=self.window)
        self._previous = float("nan")
        self.ticks = 0

    def update(self, x: float) -> bool:
        """Add f's error of one relearning tick; True once it has settled."""
        self.ticks += 1
        self._current.append(x)
        if self.ticks % self.window:
            return False
        mean, previous = float(np.mean(self._current)), self._previous
        self._previous = mean
        return bool(np.isfinite(previous) and mean > previous - self.tolerance)
