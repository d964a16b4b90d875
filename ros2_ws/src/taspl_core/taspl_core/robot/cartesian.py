"""The Cartesian step logic shared by the ROS cartesian_controller and the Gymnasium tasks.

One discrete action is an end-effector displacement. Each control tick the
stepper adds it to the current target, clamps the result to the task's
workspace box, and turns it into joint position targets with DLS IK from the
previous command, never faster than the joint speed limits allow in one
control period. Keeping the target (not the measured pose) as the base makes
repeated steps exact and the loop deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.robot.iiwa import IiwaKinematics
from taspl_core.robot.ik import DOWN, DlsIk


@dataclass(frozen=True)
class Workspace:
    """An axis-aligned box (world frame, m) the end-effector target is kept in,
    optionally cut to an annulus of horizontal distance from the robot base axis at
    the origin (`min_radius`..`max_radius`), so every target in it is reachable
    tool-down.

    A dimension with lower == upper is held fixed (the car task's x and y,
    the puck task's height).
    """

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]
    max_radius: float = float("inf")
    min_radius: float = 0.0

    def __post_init__(self) -> None:
        if any(lo > hi for lo, hi in zip(self.lower, self.upper, strict=True)):
            raise ValueError(f"workspace lower {self.lower} exceeds upper {self.upper}")

    def clamp(self, p: np.ndarray) -> np.ndarray:
        """The nearest target inside, for one point (3,) or a row of them (N, 3)."""
        q = np.clip(np.asarray(p, dtype=float), self.lower, self.upper)
        r = np.hypot(q[..., 0], q[..., 1])
        out = (r > self.max_radius) | ((r > 0.0) & (r < self.min_radius))
        if np.any(out):
            scale = np.clip(r, self.min_radius, self.max_radius) / np.where(out, r, 1.0)
            q[..., :2] *= np.where(out, scale, 1.0)[..., None]
            q = np.clip(q, self.lower, self.upper)
        return q

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> bool:
        p = np.asarray(p, dtype=float)
        inside = np.all(p >= np.subtract(self.lower, tol)) and np.all(p <= np.add(self.upper, tol))
        r = np.hypot(p[0], p[1])
        return bool(inside and self.min_radius - tol <= r <= self.max_radius + tol)


@dataclass(frozen=True)
class StepResult:
    """q: joint position command (7,); target: the clamped Cartesian target;
    clamped: the workspace changed the requested target; ik_error: m left to go."""

    q: np.ndarray
    target: np.ndarray
    clamped: bool
    ik_error: float


class CartesianStepper:
    """Stateful: `reset(q)` from the measured joints, then `step(delta)` once per control tick."""

    def __init__(
        self,
        workspace: Workspace,
        control_period: float,
        ik: DlsIk | None = None,
        axis: np.ndarray | None = DOWN,
        speed_scale: float = 1.0,
        iterations_per_step: int = 15,
    ) -> None:
        self.workspace = workspace
        self.control_period = control_period
        self.ik = ik or DlsIk()
        self.kin: IiwaKinematics = self.ik.kin
        self.axis = axis
        self.iterations_per_step = iterations_per_step
        self.max_delta = self.kin.speed_limits * speed_scale * control_period
        self.q = self.ik.nominal.copy()
        self.target = self.kin.fk(self.q).position

    def reset(self, q: np.ndarray, target: np.ndarray | None = None) -> None:
        """Start from measured joints q; the target is their tool point (clamped) unless given."""
        self.q = np.clip(np.asarray(q, dtype=float), self.kin.lower, self.kin.upper)
        p = self.kin.fk(self.q).position if target is None else np.asarray(target, dtype=float)
        self.target = self.workspace.clamp(p)

    def step(self, delta: np.ndarray, elapsed: float | None = None) -> StepResult:
        """Move the target by `delta` (m, world) within the workspace and return the joint
        command; `elapsed` (s since the last command, default a full period) scales each
        joint's budget, so speed is limited per second, not per command."""
        delta = np.asarray(delta, dtype=float)
        if delta.shape != (3,) or not np.all(np.isfinite(delta)):
            raise ValueError(f"a Cartesian step must be 3 finite numbers, got {delta!r}")
        wanted = self.target + delta
        self.target = self.workspace.clamp(wanted)
        share = 1.0 if elapsed is None else max(0.0, elapsed / self.control_period)
        share = 1.0 if share > 1.0 - 1e-6 else share  # a period, to the rounding of stamps
        return self._track(clamped=not np.allclose(wanted, self.target), share=share)

    def goto(self, target: np.ndarray) -> StepResult:
        """One speed-limited tick towards an absolute (clamped) target."""
        wanted = np.asarray(target, dtype=float)
        self.target = self.workspace.clamp(wanted)
        return self._track(clamped=not np.allclose(wanted, self.target))

    def _track(self, clamped: bool, share: float = 1.0) -> StepResult:
        res = self.ik.solve(
            self.target,
            self.q,
            axis=self.axis,
            max_delta=self.max_delta if share == 1.0 else self.max_delta * share,
            max_iterations=self.iterations_per_step,
        )
        self.q = res.q
        return StepResult(
            q=res.q.copy(), target=self.target.copy(), clamped=clamped, ik_error=res.error
        )
