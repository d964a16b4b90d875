"""Object pulling (thesis §5-5-2): drag a puck on a string along a reference path around obstacles.

State s = [x_p, y_p, d, phi]: the puck on the table and the tool relative to
it in polar form (horizontal distance d, angle phi); o = [x_p, y_p];
n(s) = [l, phi] (keep the string taut at its horizontal reach l, do not
swing round). Actions: a tool step in one of 8 directions of 5 or 15 mm per
control tick, or none, at a fixed height (continuous: any step in the 15 mm disc). Reward per step: minus how far the
puck is from done, its distance to the reference path plus the length of path
still ahead of its nearest point (m), so only pulling it along earns a return;
the episode metric, the thesis's, is the Hausdorff distance between the puck's
path and the reference. Variant `long_string`: 0.40 m
instead of 0.25 m, so the same puck path needs a wider tool path.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
from scipy.spatial.distance import directed_hausdorff

from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot import Workspace
from taspl_core.robot.steps import StepBox
from taspl_sim.models.scenes import ObjectPullingGeometry, object_pulling_xml
from taspl_sim.tasks import reference_path
from taspl_sim.tasks.base import Poses, RobotTask

NAME = "object_pulling"
STATE_NAMES = ("x_p", "y_p", "d", "phi")
STATE_UNITS = ("m", "m", "m", "rad")
OBSERVED = (0, 1)
STEP_SIZES = (0.005, 0.015)
"""Tool step magnitudes per control tick, m."""
E_O = (0.02, 0.02)
WEIGHTS = (1.0, 1.0, 0.3, 0.01)
GOAL_RADIUS = 0.03
LOOKAHEAD = 0.08
"""How far along the reference path (m) the expert aims beyond the puck's nearest point."""
WORKSPACE = Workspace(
    lower=(0.30, -0.60, 0.15), upper=(0.85, 0.60, 0.15), max_radius=0.72, min_radius=0.44
)

FEASIBLE_FRACTION = 0.9
"""A step the workspace cuts to less than this fraction of its length is not one the robot
can take from there (`ObjectPullingTask.feasible`): at the edge it moves the tool less or
not at all, where f, which rarely saw the edge, predicts the whole step. Steps along the
edge, cut by a little, are kept; at 0.5 half-cut ones were kept too, and f, relearned on
their outcomes, misled the graph's long string (docs/benchmarks.md, "Only the steps the
robot can take")."""

VARIANTS: dict[str, ObjectPullingGeometry] = {
    "nominal": ObjectPullingGeometry(),
    "long_string": ObjectPullingGeometry(string_length=0.40),
}


def _actions() -> np.ndarray:
    angles = np.arange(8) * np.pi / 4.0
    steps = [(0.0, 0.0, 0.0)]
    for m in STEP_SIZES:
        steps += [(m * np.cos(a), m * np.sin(a), 0.0) for a in angles]
    return np.round(np.array(steps), 12)


ACTIONS = _actions()
STEP_LENGTHS = np.linalg.norm(ACTIONS, axis=1)
"""Each action's tool step length (m), which `feasible` compares the clamped step with."""


def hausdorff(path: np.ndarray, reference: np.ndarray) -> float:
    """Symmetric Hausdorff distance between two point sequences (N, 2) and (M, 2), m."""
    a, b = np.asarray(path, dtype=float), np.asarray(reference, dtype=float)
    return float(max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]))


class _Reference:
    """The path with its cumulative arc length, for nearest points and look-ahead."""

    def __init__(self, points: np.ndarray) -> None:
        self.points = points
        seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
        self.arc = np.concatenate([[0.0], np.cumsum(seg)])

    def nearest(self, p: np.ndarray) -> tuple[int, float]:
        dist = np.linalg.norm(self.points - p, axis=1)
        i = int(np.argmin(dist))
        return i, float(dist[i])

    def remaining(self, i: int) -> float:
        """Path length (m) from point i to the end."""
        return float(self.arc[-1] - self.arc[i])

    def ahead(self, i: int, distance: float) -> np.ndarray:
        j = int(np.searchsorted(self.arc, self.arc[i] + distance))
        return self.points[min(j, len(self.points) - 1)]

    def tangent(self, i: int) -> np.ndarray:
        j = min(i + 1, len(self.points) - 1)
        i = j - 1
        t = self.points[j] - self.points[i]
        return t / np.linalg.norm(t)


REFERENCE = _Reference(reference_path.load())


def expert_difference(s: np.ndarray, lookahead: float | None = None) -> np.ndarray:
    """Where a person would want the puck: a point `lookahead` (default LOOKAHEAD) m further
    along the reference than the puck's nearest point on it."""
    p = np.asarray(s[:2], dtype=float)
    i, _ = REFERENCE.nearest(p)
    return REFERENCE.ahead(i, LOOKAHEAD if lookahead is None else lookahead) - p


def expert_direction(s: np.ndarray, dead_band: float = 0.0) -> np.ndarray:
    """h in {-1, 0, +1} for [x_p, y_p]: the one of 8 directions closest to where the puck
    should go (a person presses one key, or two for a diagonal), none within `dead_band` m."""
    diff = expert_difference(s)
    if np.linalg.norm(diff) <= dead_band:
        return np.zeros(2, dtype=np.int8)
    return np.where(np.abs(diff) > 0.4142 * np.max(np.abs(diff)), np.sign(diff), 0.0).astype(
        np.int8
    )


class ObjectPullingTask(RobotTask):
    name = NAME
    actions = ACTIONS
    steps = StepBox(axes=((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)), scale=max(STEP_SIZES), disc=True)
    """Continuous: any XY step up to the discrete set's longest, in every direction."""
    workspace = WORKSPACE
    tracked_bodies = ("puck", "tool")
    velocity_of = ()
    control_rate = 20.0
    """Hz, the architecture's default."""

    def __init__(
        self,
        variant: str = "nominal",
        episode_seconds: float = 40.0,
        start_noise: float = 0.01,
        **geometry: float,
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(
                f"object_pulling has no variant {variant!r}; choose from {sorted(VARIANTS)}"
            )
        self.variant = variant
        self.geometry = dataclasses.replace(VARIANTS[variant], **geometry)
        self.episode_seconds = episode_seconds
        self.start_noise = start_noise
        self.reference = REFERENCE
        reach = self.geometry.reach
        self.spec = TaskSpec(
            name=NAME,
            state_names=STATE_NAMES,
            state_units=STATE_UNITS,
            observed=OBSERVED,
            num_actions=len(ACTIONS),
            e_o=E_O,
            weights=WEIGHTS,
            null_prior=lambda s: np.stack(
                [np.full(np.shape(s)[:-1], reach), np.asarray(s)[..., 3]], axis=-1
            ),
            action_values=tuple(tuple(float(v) for v in a) for a in ACTIONS),
            angular=(3,),
            steer_prior=lambda s, o_des: self.steer(s, o_des),
            taut_dims=(2,),  # d: the string cannot be longer than it is
            feasible=self.feasible,
        )

    @property
    def xml(self) -> str:
        return object_pulling_xml(self.geometry)

    def bind(self, model: mujoco.MjModel) -> None:
        self._q = (int(model.joint("puck_x").qposadr[0]), int(model.joint("puck_y").qposadr[0]))
        self._v = (int(model.joint("puck_x").dofadr[0]), int(model.joint("puck_y").dofadr[0]))
        self._tool = int(model.body("tool").id)

    def start(
        self, rng: np.random.Generator, model: mujoco.MjModel, data: mujoco.MjData
    ) -> np.ndarray:
        """Puck near the path's start; the tool ahead along the path with the string nearly taut."""
        p0 = REFERENCE.points[0] + rng.uniform(-self.start_noise, self.start_noise, 2)
        data.qpos[list(self._q)] = p0
        tool = p0 + 0.97 * self.geometry.reach * REFERENCE.tangent(0)
        return np.array([tool[0], tool[1], self.geometry.tool_height])

    def _polar(self, puck: np.ndarray, tool: np.ndarray) -> np.ndarray:
        rel = np.asarray(tool[:2], dtype=float) - puck
        return np.array([puck[0], puck[1], np.hypot(rel[0], rel[1]), np.arctan2(rel[1], rel[0])])

    def state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        return self._polar(data.qpos[list(self._q)].copy(), data.xpos[self._tool])

    def set_state(self, model: mujoco.MjModel, data: mujoco.MjData, s: np.ndarray) -> np.ndarray:
        """The puck where s puts it (at rest, unless it is already there) and the tool at its
        polar offset; s holds no puck velocity."""
        if not np.array_equal(data.qpos[list(self._q)], s[:2]):
            data.qpos[list(self._q)] = s[:2]
            data.qvel[list(self._v)] = 0.0
        return self.tool_at(s)

    def tool_at(self, s: np.ndarray) -> np.ndarray:
        """The tool's position (world, m) at s's polar offset from the puck."""
        d, phi = float(s[2]), float(s[3])
        return np.array([s[0] + d * np.cos(phi), s[1] + d * np.sin(phi), self.geometry.tool_height])

    def feasible(self, s: np.ndarray) -> np.ndarray:
        """Per action, whether the workspace leaves at least FEASIBLE_FRACTION of its tool
        step from the tool's place in s (holding still always can)."""
        tool = self.workspace.clamp(self.tool_at(np.asarray(s, dtype=float)))
        moved = np.linalg.norm(self.workspace.clamp(tool + ACTIONS) - tool, axis=1)
        return moved >= FEASIBLE_FRACTION * STEP_LENGTHS - 1e-12

    def holding_tool(self, s: np.ndarray) -> np.ndarray | None:
        """A string now too short for the tool-to-puck distance d = s[2]: the tool moved in,
        along the string's bearing, to where it is just taut; otherwise where it is."""
        d, phi, reach = float(s[2]), float(s[3]), self.geometry.reach
        if d <= reach:
            return None
        offset = reach * np.array([np.cos(phi), np.sin(phi)])
        return self.workspace.clamp(np.array([*(s[:2] + offset), self.geometry.tool_height]))

    def measure(self, poses: Poses) -> np.ndarray:
        puck, _ = poses["puck"]
        tool, _ = poses["tool"]
        return self._polar(np.asarray(puck[:2], dtype=float), np.asarray(tool, dtype=float))

    def reward(self, s: np.ndarray) -> float:
        """Minus (distance to the path + path still ahead), m: a puck left at the start pays
        about the whole path (0.59 m) every step."""
        i, off = REFERENCE.nearest(np.asarray(s[:2]))
        return -(off + REFERENCE.remaining(i))

    def success(self, s: np.ndarray) -> bool:
        return bool(np.linalg.norm(np.asarray(s[:2]) - REFERENCE.points[-1]) < GOAL_RADIUS)

    def episode_metric(self, observations: np.ndarray) -> float:
        """The thesis' metric: Hausdorff distance (m) of the puck's path o = [x_p, y_p] over an
        episode, (T, 2), to the reference path."""
        return hausdorff(np.asarray(observations)[:, :2], REFERENCE.points)

    def expert_difference(self, s: np.ndarray) -> np.ndarray:
        return expert_difference(s)

    def expert_direction(self, s: np.ndarray, dead_band: np.ndarray | float = 0.0) -> np.ndarray:
        return expert_direction(s, float(np.max(dead_band)))

    def steer(self, s: np.ndarray, o_des: np.ndarray) -> np.ndarray:
        """n(s, o_des) = [l, bearing of o_des from the puck]: the string taut and turned the
        way the puck should go, the only way a string can pull it there (where o_des is the
        puck itself, the bearing it has)."""
        s = np.asarray(s, dtype=float)
        diff = np.asarray(o_des, dtype=float) - s[..., :2]
        reach = np.full(diff.shape[:-1], self.geometry.reach)
        bearing = np.arctan2(diff[..., 1], diff[..., 0])
        still = np.linalg.norm(diff, axis=-1) < 1e-6  # o_des = o: leave the string where it is
        return np.stack([reach, np.where(still, s[..., 3], bearing)], axis=-1)

    def expert_null(self, s: np.ndarray) -> np.ndarray:
        """n(s, o_des) at the expert's wish: the string taut and turned where the puck should go."""
        return self.steer(s, np.asarray(s[:2], dtype=float) + expert_difference(s))

    def overlay_point(self, data: mujoco.MjData, o: np.ndarray) -> np.ndarray:
        """World position of the puck's centre at o = [x_p, y_p] (the task's x, y are the
        world's, on the table): where the viewer marks an observation (o_des)."""
        return np.array([float(o[0]), float(o[1]), self.geometry.puck_half_height])

    def overlay_axes(self, data: mujoco.MjData) -> np.ndarray:
        """(2, 3): x_p and y_p grow along world x and y (the viewer's correction arrow)."""
        return np.eye(3)[:2]
