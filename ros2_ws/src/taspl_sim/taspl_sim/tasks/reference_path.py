"""The puck's reference path: from start to goal, around the two obstacles.

The thesis recorded its reference by teleoperation; here it is designed: an
S in polar coordinates about the robot base (radius 0.55 +- 0.07 m over
-0.62..0.30 rad), so the tool can lead the puck along it with either string
while staying within reach, and each obstacle sits inside one bend. The
points ship as `data/puck_reference.csv`; `python -m
taspl_sim.tasks.reference_path` rewrites that file from this design.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

ALPHA = (-0.62, 0.30)
RADIUS = 0.55
AMPLITUDE = 0.07
POINTS = 200


def design(points: int = POINTS) -> np.ndarray:
    """(points, 2) x, y of the designed path, m."""
    u = np.linspace(0.0, 1.0, points)
    alpha = ALPHA[0] + u * (ALPHA[1] - ALPHA[0])
    r = RADIUS + AMPLITUDE * np.sin(2.0 * np.pi * u)
    return np.column_stack([r * np.cos(alpha), r * np.sin(alpha)])


def obstacle_centres(radius_offset: float = 0.035) -> tuple[tuple[float, float], ...]:
    """Where the obstacles go: on the inside of each bend, `radius_offset` from the path's mean radius."""
    out = []
    for u, sign in ((0.25, -1.0), (0.75, 1.0)):
        alpha = ALPHA[0] + u * (ALPHA[1] - ALPHA[0])
        r = RADIUS + sign * radius_offset
        out.append((round(r * np.cos(alpha), 4), round(r * np.sin(alpha), 4)))
    return tuple(out)


def load() -> np.ndarray:
    """The shipped reference path, (N, 2) x, y in the world frame, m."""
    text = resources.files("taspl_sim").joinpath("data/puck_reference.csv").read_text()
    return np.loadtxt(text.splitlines(), delimiter=",", skiprows=1)


def _write(path: Path) -> None:
    np.savetxt(path, design(), delimiter=",", header="x,y", comments="", fmt="%.5f")


if __name__ == "__main__":
    _write(Path(__file__).resolve().parent.parent / "data" / "puck_reference.csv")
