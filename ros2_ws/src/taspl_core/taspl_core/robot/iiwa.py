"""KUKA iiwa 7 R800 and 14 R820 kinematics from the public data (FACTS.md), in plain numpy.

The chain is the usual spherical-shoulder / spherical-wrist one: A1 z, A2 y,
A3 z, A4 -y, A5 z, A6 y, A7 z. On the iiwa 7 the A2, A4 and A6 axes are
0.340, 0.740 and 1.140 m above the base and the flange 0.126 m beyond A6
(iiwa 14: 0.360, 0.780, 1.180 and 0.126). Zero is the arm straight up.
`MODELS` holds each model's lengths and limits, once; the MuJoCo model in
taspl_sim is generated from the iiwa 7's, so this forward kinematics and
MuJoCo's agree (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

JOINT_NAMES: tuple[str, ...] = tuple(f"lbr_A{i}" for i in range(1, 8))
"""Joint names as lbr_fri_ros2_stack publishes them on /joint_states."""


@dataclass(frozen=True)
class IiwaModel:
    """One iiwa's public data (lbr_description): its joints' offsets along the arm, the
    flange beyond A7, and its joint position and speed limits."""

    name: str
    heights_m: tuple[float, ...]  # joint i above joint i-1 (A1: above the base)
    flange_m: float  # the flange beyond A7
    joint_limits_deg: tuple[float, ...]
    speed_limits_deg: tuple[float, ...]


MODELS = {
    "iiwa7": IiwaModel(
        "iiwa7", (0.15, 0.19, 0.20, 0.20, 0.20, 0.20, 0.06), 0.066,
        (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0),
        (98.0, 98.0, 100.0, 130.0, 140.0, 180.0, 180.0),
    ),  # A2, A4, A6 at 0.340, 0.740, 1.140 m; flange 0.126 m beyond A6
    "iiwa14": IiwaModel(
        "iiwa14", (0.1575, 0.2025, 0.2045, 0.2155, 0.1845, 0.2155, 0.081), 0.045,
        (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0),
        (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0),
    ),  # A2, A4, A6 at 0.360, 0.780, 1.180 m; flange 0.126 m beyond A6
}  # fmt: skip
"""The iiwa models a controller can drive (`robot_model`); the simulator models the iiwa 7."""


def iiwa_model(name: str) -> IiwaModel:
    if name not in MODELS:
        raise ValueError(f"unknown robot_model {name!r}; known: {', '.join(MODELS)}")
    return MODELS[name]


JOINT_LIMITS = np.deg2rad(MODELS["iiwa7"].joint_limits_deg)
"""The iiwa 7's symmetric position limits, rad."""

SPEED_LIMITS = np.deg2rad(MODELS["iiwa7"].speed_limits_deg)
"""The iiwa 7's maximum joint speeds, rad/s."""

JOINT_AXES = np.array(
    [[0, 0, 1], [0, 1, 0], [0, 0, 1], [0, -1, 0], [0, 0, 1], [0, 1, 0], [0, 0, 1]], dtype=float
)
"""Each joint's axis in its own (parent-aligned) frame."""

JOINT_OFFSETS = np.array([[0.0, 0.0, h] for h in MODELS["iiwa7"].heights_m])
"""The iiwa 7's joint i in the frame of joint i-1 (joint 1: in the base frame), m.

Cumulative heights 0.15, 0.34 (A2, shoulder), 0.54, 0.74 (A4, elbow), 0.94,
1.14 (A6, wrist), 1.20; only the A2/A4/A6 heights matter kinematically.
"""

FLANGE_OFFSET = np.array([0.0, 0.0, MODELS["iiwa7"].flange_m])
"""The iiwa 7's flange in the A7 frame: 0.126 m from the wrist (A6) as FACTS.md gives."""

TOOL_LENGTH = 0.06
"""The simple tool (a hook for the thread / string) beyond the flange, m."""

NOMINAL_Q = np.deg2rad([0.0, 35.0, 0.0, -80.0, 0.0, 65.0, 0.0])
"""A comfortable elbow-up posture with the tool pointing down, used as IK seed and null-space bias."""


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation about one of the chain's axes (+z, +y or -y)."""
    c, s = np.cos(angle), np.sin(angle)
    if axis[2]:
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    s = s * axis[1]
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass(frozen=True)
class Pose:
    """A frame in the world: position (3,) and rotation matrix (3, 3)."""

    position: np.ndarray
    rotation: np.ndarray


class IiwaKinematics:
    """Forward kinematics and geometric Jacobian of an iiwa (`model`: iiwa7, iiwa14) to
    its tool point.

    `base` is where the robot base stands in the world (the tasks put it at
    the origin); `tool_length` is the distance of the end-effector point along
    the flange z-axis.
    """

    n_joints = 7

    def __init__(
        self, base: np.ndarray | None = None, tool_length: float = TOOL_LENGTH, model: str = "iiwa7"
    ) -> None:
        self.model = iiwa_model(model)
        self.base = np.zeros(3) if base is None else np.asarray(base, dtype=float)
        self.offsets = np.array([[0.0, 0.0, h] for h in self.model.heights_m])
        self.tool = np.array([0.0, 0.0, self.model.flange_m + tool_length])
        self.upper = np.deg2rad(self.model.joint_limits_deg)
        self.lower = -self.upper
        self.speed_limits = np.deg2rad(self.model.speed_limits_deg)

    def _frames(self, q: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray], Pose]:
        """Joint positions and world axes, and the tool pose."""
        R = np.eye(3)
        p = self.base.copy()
        origins, axes = [], []
        for i in range(self.n_joints):
            p = p + R @ self.offsets[i]
            axis_world = R @ JOINT_AXES[i]
            origins.append(p)
            axes.append(axis_world)
            R = R @ _rot(JOINT_AXES[i], float(q[i]))
        return origins, axes, Pose(p + R @ self.tool, R)

    def fk(self, q: np.ndarray) -> Pose:
        """Tool pose in the world for joint angles q (7,)."""
        return self._frames(np.asarray(q, dtype=float))[2]

    def jacobian(self, q: np.ndarray) -> tuple[Pose, np.ndarray]:
        """Tool pose and its 6x7 geometric Jacobian (rows: linear xyz, angular xyz)."""
        origins, axes, pose = self._frames(np.asarray(q, dtype=float))
        A = np.array(axes).T
        r = pose.position[:, None] - np.array(origins).T
        J = np.empty((6, self.n_joints))
        J[0] = A[1] * r[2] - A[2] * r[1]
        J[1] = A[2] * r[0] - A[0] * r[2]
        J[2] = A[0] * r[1] - A[1] * r[0]
        J[3:] = A
        return pose, J

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))
