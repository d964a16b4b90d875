"""Mocap poses -> task state, without ROS: the tracker node's logic.

Samples arrive per body and are assembled into frames by `FrameAssembler`
(each body's sample nearest the reference body's in stamp, within `sync_ns`:
real streams stamp each body on its own), processed in stamp order, so the
result does not depend on the order in which topics are delivered. Velocities are finite differences between frames, low-pass
filtered (first order, time constant `tau`); a gap longer than `max_gap`
(a dropped stream, or the simulator's reset) restarts them at zero. One state
is emitted per control period: for the first frame at or after each tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from taspl_sim.frames import FrameAssembler
from taspl_sim.tasks.base import RobotTask

MAX_WAIT_S = 0.05
"""A frame still missing a body this far behind the reference stream is dropped."""


def pose_topic(namespace: str, body: str) -> str:
    """vrpn_mocap-style topic of one rigid body: <namespace>/<body>/pose."""
    return f"{namespace.rstrip('/')}/{body}/pose"


class BaseFrame:
    """Poses from the mocap system's world into the robot base's frame, the frame the tasks
    measure in (the simulator puts the base at its world origin). `base_in_mocap` is the
    base's pose in the mocap world: x, y, z (m), qw, qx, qy, qz."""

    def __init__(self, base_in_mocap: Sequence[float]) -> None:
        v = np.asarray(base_in_mocap, dtype=float)
        if v.shape != (7,) or not np.all(np.isfinite(v)) or np.linalg.norm(v[3:]) < 0.5:
            raise ValueError(
                f"base_in_mocap needs x, y, z, qw, qx, qy, qz (a unit quaternion), got {list(v)}"
            )
        self.translation = v[:3]
        self.to_base = Rotation.from_quat(v[3:], scalar_first=True).inv()
        self.identity = bool(np.allclose(v, [0, 0, 0, 1, 0, 0, 0]))

    def apply(self, position: np.ndarray, quat_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self.identity:
            return position, quat_wxyz
        p = self.to_base.apply(np.asarray(position, dtype=float) - self.translation)
        q = (self.to_base * Rotation.from_quat(quat_wxyz, scalar_first=True)).as_quat(
            scalar_first=True
        )
        return p, q


@dataclass(frozen=True)
class Estimate:
    stamp_ns: int
    s: np.ndarray


class StateEstimator:
    """Feed `add(body, stamp_ns, position, quaternion)`; it returns the states due, if any."""

    def __init__(
        self,
        task: RobotTask,
        control_period: float,
        tau: float = 0.01,
        max_gap: float = 0.25,
        noise_std: Sequence[float] = (),
        seed: int = 0,
        sync_ns: int = 4_000_000,
        max_pending: int = 1000,
    ) -> None:
        """`sync_ns`: the most the stamps of one frame's bodies may differ."""
        self.task = task
        self.bodies = tuple(task.tracked_bodies)
        self.period_ns = round(control_period * 1e9)
        self.tau = tau
        self.max_gap_ns = round(max_gap * 1e9)
        self.frames_in = FrameAssembler(self.bodies, sync_ns, round(MAX_WAIT_S * 1e9), max_pending)
        n = task.spec.state_dim
        self.noise = np.zeros(n) if len(noise_std) == 0 else np.asarray(noise_std, dtype=float)
        if self.noise.shape != (n,):
            raise ValueError(
                f"noise_std needs {n} entries (one per state dim), got {len(noise_std)}"
            )
        self.rng = np.random.default_rng(seed)
        self.reset()

    @property
    def frames(self) -> int:
        """Complete frames used so far."""
        return self.frames_in.frames

    @property
    def dropped(self) -> int:
        """Frames lost for a body's missing sample (or a sample later than its frame)."""
        return self.frames_in.dropped + self.frames_in.late

    def reset(self) -> None:
        self._last_ns: int | None = None
        self._last_raw: np.ndarray | None = None
        self._vel: np.ndarray | None = None
        self._last_tick: int | None = None

    def add(
        self, body: str, stamp_ns: int, position: np.ndarray, quaternion: np.ndarray
    ) -> list[Estimate]:
        pose = (np.asarray(position, dtype=float), np.asarray(quaternion, dtype=float))
        out = []
        for frame_ns, poses in self.frames_in.add(body, stamp_ns, pose):
            if (est := self._frame(frame_ns, poses)) is not None:
                out.append(est)
        return out

    def _frame(self, stamp_ns: int, poses: dict) -> Estimate | None:
        raw = self.task.measure(poses)
        measured = ~np.isnan(raw)
        raw = np.where(measured, raw + self.rng.normal(0.0, 1.0, raw.shape) * self.noise, raw)
        gap = None if self._last_ns is None else stamp_ns - self._last_ns
        if gap is None or gap > self.max_gap_ns or gap <= 0:
            self.reset()
            vel = np.zeros(len(self.task.velocity_of))
        else:
            dt = gap * 1e-9
            src = [s for _, s in self.task.velocity_of]
            fd = (raw[src] - self._last_raw[src]) / dt
            alpha = 1.0 if self.tau <= 0 else dt / (self.tau + dt)
            vel = self._vel + alpha * (fd - self._vel)
        self._last_ns, self._last_raw, self._vel = stamp_ns, raw, vel
        s = raw.copy()
        for (dst, _), v in zip(self.task.velocity_of, vel, strict=True):
            s[dst] = v
        tick = stamp_ns // self.period_ns
        if self._last_tick is not None and tick <= self._last_tick:
            return None
        self._last_tick = tick
        return Estimate(stamp_ns, s)
