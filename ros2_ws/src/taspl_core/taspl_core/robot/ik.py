"""Damped-least-squares inverse kinematics that respects joint and speed limits.

Position is the task; the tool axis is kept pointing along a given direction
(down, by default) as a secondary, weighted task, and the two remaining
redundant degrees of freedom are pulled towards a nominal posture in the null
space, so the arm does not wander over long teaching sessions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from taspl_core.robot.iiwa import NOMINAL_Q, IiwaKinematics

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class IkResult:
    """q: the solution (within limits); error: remaining position error, m; converged: error <= tol."""

    q: np.ndarray
    error: float
    converged: bool
    iterations: int


class DlsIk:
    """`solve(target, q_seed)` -> joint angles putting the tool point at `target`.

    damping: lambda of dq = J^T (J J^T + lambda^2 I)^-1 e; axis_weight scales
    the pointing error against metres; margin keeps solutions that far
    (rad) inside the joint limits.
    """

    def __init__(
        self,
        kin: IiwaKinematics | None = None,
        damping: float = 0.005,
        axis_weight: float = 0.3,
        null_gain: float = 0.01,
        nominal: np.ndarray | None = None,
        margin: float = np.deg2rad(2.0),
        tol: float = 2e-4,
        max_iterations: int = 100,
    ) -> None:
        self.kin = kin or IiwaKinematics()
        self.damping = damping
        self.axis_weight = axis_weight
        self.null_gain = null_gain
        self.nominal = NOMINAL_Q.copy() if nominal is None else np.asarray(nominal, dtype=float)
        self.lower = self.kin.lower + margin
        self.upper = self.kin.upper - margin
        self.tol = tol
        self.max_iterations = max_iterations

    def solve(
        self,
        target: np.ndarray,
        q_seed: np.ndarray,
        axis: np.ndarray | None = DOWN,
        max_delta: np.ndarray | None = None,
        max_iterations: int | None = None,
    ) -> IkResult:
        """Iterate DLS from q_seed; `axis=None` drops the pointing task.

        `max_delta` (7,) bounds |q - q_seed| per joint (speed limit x period):
        a longer move is scaled down uniformly, so the joint-space direction
        is kept and the tool gets there over several calls. `max_iterations` overrides the
        solver's own cap (the stepper uses a few per tick, warm-started from the last one).
        """
        target = np.asarray(target, dtype=float)
        q0 = np.clip(np.asarray(q_seed, dtype=float), self.lower, self.upper)
        q = q0.copy()
        lam2 = self.damping**2
        err = np.inf
        it = 0
        iterations = self.max_iterations if max_iterations is None else max_iterations
        for it in range(1, iterations + 1):  # noqa: B007 - `it` is reported
            pose, J = self.kin.jacobian(q)
            e_pos = target - pose.position
            err = float(np.linalg.norm(e_pos))
            rows, errs = [J[:3]], [e_pos]
            if axis is not None:
                z = pose.rotation[:, 2]
                e_rot = np.array(
                    [
                        z[1] * axis[2] - z[2] * axis[1],
                        z[2] * axis[0] - z[0] * axis[2],
                        z[0] * axis[1] - z[1] * axis[0],
                    ]
                )
                perp = pose.rotation[:, :2].T
                rows.append(self.axis_weight * perp @ J[3:])
                errs.append(self.axis_weight * perp @ e_rot)
                axis_err = float(np.linalg.norm(e_rot))
            else:
                axis_err = 0.0
            if err <= self.tol and axis_err <= 2e-3:
                break
            A = np.vstack(rows)
            e = np.concatenate(errs)
            A_pinv = A.T @ np.linalg.inv(A @ A.T + lam2 * np.eye(A.shape[0]))
            dq = A_pinv @ e
            dq += (np.eye(7) - A_pinv @ A) @ (self.null_gain * (self.nominal - q))
            step = np.max(np.abs(dq))
            if step > 0.3:
                dq *= 0.3 / step
            q = np.clip(q + dq, self.lower, self.upper)
        if max_delta is not None:
            delta = q - q0
            ratio = np.max(np.abs(delta) / np.asarray(max_delta, dtype=float))
            if ratio > 1.0:
                q = q0 + delta / ratio
                err = float(np.linalg.norm(target - self.kin.fk(q).position))
        return IkResult(q=q, error=err, converged=err <= self.tol, iterations=it)
