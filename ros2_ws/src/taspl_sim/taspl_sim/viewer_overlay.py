"""What the MuJoCo viewer shows a person who teaches, without ROS.

To judge whether to correct, a person compares where pi_o wants the car or the puck next
(o_des) with where it is and where it should go. So the scene gets a marker at o_des, an
arrow for the last correction applied (it fades within `CORRECTION_S` of wall time, so an
old one is never read as new) and, for the puck, its reference path on the table; the text
gives the learner's status line and the numbers. `Overlay` keeps the latest inputs and
appends them to any mjvScene (the passive viewer's `user_scn`, or a `mujoco.Renderer`'s
scene); the task maps observations to the world (`overlay_point`, `overlay_axes`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from taspl_core.method.readout import correction_text

MARKER_RGBA = (1.0, 0.1, 0.85, 0.65)
"""o_des: magenta, a colour nothing in either scene has; see-through, hiding nothing behind."""
ARROW_RGBA = (1.0, 0.5, 0.0, 1.0)
PATH_RGBA = (1.0, 1.0, 1.0, 0.9)
MARKER_RADIUS = 0.03
PIN_HEIGHT = 0.12
"""The marker's head floats this high (m) above o_des on a pin: the car or puck, mostly
near o_des, would hide a marker at the point itself."""
ARROW_LENGTH = 0.2
"""mjv_connector's length of a correction arrow, m; MuJoCo 4 draws an arrow to half of it."""
ARROW_LIFT = 0.06
"""Correction arrows start this high (m) above the object, so it does not hide them."""
ARROW_STACK = 0.05
"""Height (m) between the arrows of dims that share a direction (the car's x and xdot)."""
PATH_STEP = 4
"""Draw every 4th point of the reference path: the look of the curve at a quarter the geoms."""
CORRECTION_S = 1.0
"""Wall seconds a correction stays drawn; it fades over the second half."""
NO_ROTATION = np.eye(3).ravel()


@dataclass
class View:
    """A free camera: where a person looks from (mjvCamera's fields)."""

    lookat: np.ndarray
    distance: float
    azimuth: float
    elevation: float


VIEWS = {"car_balance": (1.7, -12.0), "object_pulling": (1.5, -40.0)}
"""Task -> (camera distance m, elevation deg): the car from the side; the table obliquely,
low enough that the arm, reaching over it to lead the puck, hides little of the path."""


class Overlay:
    """The latest o_des, correction and status of one task's window, and how they look."""

    def __init__(self, task: Any, correction_s: float = CORRECTION_S) -> None:
        self.task = task
        self.correction_s = correction_s
        self.o_des: np.ndarray | None = None
        self.names: tuple[str, ...] = ()
        self.units: tuple[str, ...] = ()
        self.h: np.ndarray | None = None
        self.h_time = -math.inf
        self.status = ""
        """The learner's status line (status_text of its LearnerStatus, set by the viewer)."""

    def set_desired(
        self, o_des: Sequence[float], names: Sequence[str] = (), units: Sequence[str] = ()
    ) -> None:
        self.o_des = np.asarray(o_des, dtype=float)
        self.names, self.units = tuple(names), tuple(units)

    def set_correction(self, h: Sequence[int], now: float) -> None:
        self.h, self.h_time = np.asarray(h, dtype=float), now

    def _observed(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        return self.task.state(model, data)[list(self.task.spec.observed)]

    def _correction_alpha(self, now: float) -> float:
        """1 for the first half of `correction_s`, then down to 0 (then nothing is drawn)."""
        if self.h is None or not np.any(self.h):
            return 0.0
        return float(np.clip(2.0 * (1.0 - (now - self.h_time) / self.correction_s), 0.0, 1.0))

    def add_path(self, scn: mujoco.MjvScene) -> None:
        """The task's reference path, if it has one, as thin capsules just above the table."""
        reference = getattr(self.task, "reference", None)
        if reference is None:
            return
        xy = np.vstack([reference.points[::PATH_STEP], reference.points[-1:]])
        pts = np.column_stack([xy, np.full(len(xy), 0.003)])
        for a, b in itertools.pairwise(pts):
            _connector(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.004, a, b, PATH_RGBA)

    def add_markers(
        self, scn: mujoco.MjvScene, model: mujoco.MjModel, data: mujoco.MjData, now: float
    ) -> None:
        """The o_des marker and the last correction's arrows, where the objects are now."""
        up = np.array([0.0, 0.0, 1.0])
        if self.o_des is not None and np.all(np.isfinite(self.o_des)):
            point = self.task.overlay_point(data, self.o_des)
            head = point + PIN_HEIGHT * up
            _connector(scn, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.003, point, head, MARKER_RGBA)
            _sphere(scn, head, MARKER_RADIUS, MARKER_RGBA)
            _label(scn, head + 1.5 * MARKER_RADIUS * up, "o_des")
            _sphere(scn, point, 0.6 * MARKER_RADIUS, MARKER_RGBA)
        alpha = self._correction_alpha(now)
        if alpha <= 0.0:
            return
        rgba = (*ARROW_RGBA[:3], ARROW_RGBA[3] * alpha)
        start = self.task.overlay_point(data, self._observed(model, data)) + ARROW_LIFT * up
        for slot, name, direction in self.arrows(data):
            lift = start + slot * ARROW_STACK * up
            _connector(
                scn, mujoco.mjtGeom.mjGEOM_ARROW, 0.012, lift, lift + ARROW_LENGTH * direction, rgba
            )
            if name:
                _label(scn, lift + 0.02 * up, name)

    def arrows(self, data: mujoco.MjData) -> list[tuple[int, str, np.ndarray]]:
        """(height slot, label, unit world direction) of each arrow of the last correction:
        one along sum h_i axis_i when the dims' axes are independent (the puck's diagonal),
        else one per non-zero dim in slot i, named (the car's x and xdot both run along the
        track: one arrow for "more x, less xdot" would cancel)."""
        if self.h is None:
            return []
        axes = np.asarray(self.task.overlay_axes(data), dtype=float)
        if np.linalg.matrix_rank(axes) == len(axes):
            v = self.h @ axes
            n = float(np.linalg.norm(v))
            return [(0, "", v / n)] if n > 0 else []
        return [
            (i, self._name(i), np.sign(hi) * a / np.linalg.norm(a))
            for i, (hi, a) in enumerate(zip(self.h, axes, strict=True))
            if hi != 0
        ]

    def text(self, model: mujoco.MjModel, data: mujoco.MjData, now: float) -> tuple[str, str]:
        """(labels, values), one row each: the learner's status line, o_des, o now, the last
        correction while its arrow shows. Both empty before the learner says anything."""
        rows = []
        if self.status:
            rows.append(("learner", self.status))
        if self.o_des is not None:
            rows.append(("o_des", self._values(self.o_des)))
            rows.append(("o now", self._values(self._observed(model, data))))
        if self._correction_alpha(now) > 0.0 and self.h is not None:
            rows.append(("correction", correction_text(self.h, self.names)))
        return "\n".join(r[0] for r in rows), "\n".join(r[1] for r in rows)

    def _name(self, i: int) -> str:
        return self.names[i] if i < len(self.names) else f"dim {i}"

    def _values(self, o: np.ndarray) -> str:
        units = self.units if len(self.units) == len(o) else ("",) * len(o)
        return "   ".join(
            f"{self._name(i)} {v:+.3f} {u}".rstrip()
            for i, (v, u) in enumerate(zip(o, units, strict=True))
        )


def view(task: Any, data: mujoco.MjData) -> View:
    """A camera that shows the task with "more" of o's first dim to the right, as the keys
    have it (right arrow = more): centred on the reference path if there is one, else on
    o = 0 (the car's goal, the track's centre)."""
    distance, elevation = VIEWS.get(task.name, (2.0, -20.0))
    reference = getattr(task, "reference", None)
    if reference is not None:
        lookat = np.append(reference.points.mean(axis=0), 0.0)
    else:
        lookat = task.overlay_point(data, np.zeros(len(task.spec.observed)))
    ax, ay = task.overlay_axes(data)[0][:2]
    azimuth = math.degrees(math.atan2(ax, -ay))
    return View(np.asarray(lookat, dtype=float), distance, azimuth, elevation)


def _next(scn: mujoco.MjvScene) -> Any | None:
    """The next free geom of `scn`, counted in; None when the scene is full."""
    if scn.ngeom >= scn.maxgeom:
        return None
    scn.ngeom += 1
    return scn.geoms[scn.ngeom - 1]


def _annotation(g: Any, rgba: Sequence[float]) -> None:
    """Drawn as a mark, not a thing: no shadow (it could read as an object on the table),
    lit a little from within so it shows in the shade, blended where see-through."""
    g.castshadow = False
    g.emission = 0.3
    g.transparent = rgba[3] < 1.0


def _sphere(scn: mujoco.MjvScene, pos: np.ndarray, radius: float, rgba: Sequence[float]) -> None:
    if (g := _next(scn)) is None:
        return
    mujoco.mjv_initGeom(
        g,
        mujoco.mjtGeom.mjGEOM_SPHERE,
        np.full(3, radius),
        np.asarray(pos, dtype=float),
        NO_ROTATION,
        np.asarray(rgba, np.float32),
    )
    _annotation(g, rgba)


def _label(scn: mujoco.MjvScene, pos: np.ndarray, text: str) -> None:
    """A text at `pos` (its box is drawn to the right of it, above what it names)."""
    if (g := _next(scn)) is None:
        return
    mujoco.mjv_initGeom(
        g,
        mujoco.mjtGeom.mjGEOM_LABEL,
        np.zeros(3),
        np.asarray(pos, dtype=float),
        NO_ROTATION,
        np.ones(4, np.float32),
    )
    g.label = text


def _connector(
    scn: mujoco.MjvScene,
    kind: int,
    width: float,
    a: np.ndarray,
    b: np.ndarray,
    rgba: Sequence[float],
) -> None:
    if (g := _next(scn)) is None:
        return
    mujoco.mjv_initGeom(
        g, kind, np.zeros(3), np.zeros(3), NO_ROTATION, np.asarray(rgba, np.float32)
    )
    mujoco.mjv_connector(g, kind, width, np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    _annotation(g, rgba)
