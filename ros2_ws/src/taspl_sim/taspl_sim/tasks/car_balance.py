"""Car balancing (thesis §5-5-1): tilt a hinged track by a thread so the car rests at its centre.

State s = [x, xdot, theta, thetadot] (car along the track from its centre,
positive towards the thread end B; theta > 0 lifts end B), observation
o = [x, xdot], n(s) = [0, 0]. Actions: the tool moves along z by one of
ACTION_STEPS per control tick (continuous: any step within the largest), kept in
[0.15, 0.65] m. Reward -1 per step until the car is centred and nearly still
(then the episode ends).

Variants: `nominal` (pull end B up), `push` (press end A down: a tool motion
has the opposite effect on the car), `pivot_moved` (hinge 0.25 m towards
end A: the lever to the thread is 1.5x longer, so larger motions are needed).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot import Workspace
from taspl_core.robot.steps import StepBox
from taspl_sim.models.scenes import CAR_HEIGHT, CarBalanceGeometry, car_balance_xml
from taspl_sim.tasks.base import Poses, RobotTask, quat_to_matrix

NAME = "car_balance"
STATE_NAMES = ("x", "xdot", "theta", "thetadot")
STATE_UNITS = ("m", "m/s", "rad", "rad/s")
OBSERVED = (0, 1)
ACTION_STEPS = (-0.02, -0.01, 0.0, 0.01, 0.02)
"""Tool z displacement per control tick, m (up to 0.4 m/s at 20 Hz)."""
Z_RANGE = (0.15, 0.65)
E_O = (0.05, 0.05)
WEIGHTS = (1.0, 1.0, 0.05, 0.002)
TAUT_MARGIN = 0.005
"""The tool's z range stops this short (m) of where the track would reach its end stops,
inside [0.15, 0.65]: beyond them the thread goes slack (or the strut lifts off) and the
tool's position is invisible in s, so no state-space model could tell what a step does."""
CENTRED = 0.03
"""|x| (m) and |xdot| (m/s) below this count as centred and nearly still."""

VARIANTS: dict[str, CarBalanceGeometry] = {
    "nominal": CarBalanceGeometry(),
    "push": CarBalanceGeometry(push=True),
    "pivot_moved": CarBalanceGeometry(pivot=-0.25),
}


def null_prior(s: np.ndarray) -> np.ndarray:
    """n(s) = [0, 0]: the track level and still, whatever the car does."""
    s = np.asarray(s, dtype=float)
    return np.zeros((*s.shape[:-1], 2))


SPEC = TaskSpec(
    name=NAME,
    state_names=STATE_NAMES,
    state_units=STATE_UNITS,
    observed=OBSERVED,
    num_actions=len(ACTION_STEPS),
    e_o=E_O,
    weights=WEIGHTS,
    null_prior=null_prior,
    action_values=tuple((0.0, 0.0, dz) for dz in ACTION_STEPS),
)


def expert_difference(s: np.ndarray, gain: float = 1.0, max_speed: float = 0.15) -> np.ndarray:
    """A person's wish: the car towards the centre, at a speed proportional to the distance."""
    x, xdot = float(s[0]), float(s[1])
    v_des = float(np.clip(-gain * x, -max_speed, max_speed))
    return np.array([-x, v_des - xdot])


def expert_direction(s: np.ndarray, dead_band: float = 0.0) -> np.ndarray:
    """h in {-1, 0, +1} for [x, xdot] (see RobotTask.expert_direction)."""
    diff = expert_difference(s)
    return np.where(np.abs(diff) > dead_band, np.sign(diff), 0.0).astype(np.int8)


class CarBalanceTask(RobotTask):
    name = NAME
    spec = SPEC
    actions = np.array(SPEC.action_values)
    steps = StepBox(axes=((0.0, 0.0, 1.0),), scale=max(ACTION_STEPS))
    """Continuous: any z step up to the discrete set's largest, either way."""
    tracked_bodies = ("track", "car")
    velocity_of = ((1, 0), (3, 2))
    control_rate = 5.0
    """Hz. At 20 Hz one step changes the next xdot by at most 7 mm/s, below what an FDM
    learned from random exploration resolves (IIDM choices then agree with the true
    model's 17% of the time); at 5 Hz the spread is 0.12 m/s and agreement 80%."""

    def __init__(
        self,
        variant: str = "nominal",
        episode_seconds: float = 50.0,
        start_range: tuple[float, float] = (0.15, 0.35),
        **geometry: float,
    ) -> None:
        if variant not in VARIANTS:
            raise ValueError(
                f"car_balance has no variant {variant!r}; choose from {sorted(VARIANTS)}"
            )
        self.variant = variant
        self.geometry = dataclasses.replace(VARIANTS[variant], **geometry)
        self.episode_seconds = episode_seconds
        self.start_range = start_range
        tool = self.geometry.level_tool_position
        taut = self.geometry.lever * np.sin(self.geometry.tilt_limit) - TAUT_MARGIN
        z_lo, z_hi = max(Z_RANGE[0], tool[2] - taut), min(Z_RANGE[1], tool[2] + taut)
        x, y = float(tool[0]), float(tool[1])
        self.workspace = Workspace(lower=(x, y, float(z_lo)), upper=(x, y, float(z_hi)))

    @property
    def xml(self) -> str:
        return car_balance_xml(self.geometry)

    def bind(self, model: mujoco.MjModel) -> None:
        slide, hinge = model.joint("car_slide"), model.joint("track_hinge")
        self._q = (int(slide.qposadr[0]), int(hinge.qposadr[0]))
        self._v = (int(slide.dofadr[0]), int(hinge.dofadr[0]))

    def start(
        self, rng: np.random.Generator, model: mujoco.MjModel, data: mujoco.MjData
    ) -> np.ndarray:
        """Car at rest 0.15-0.35 m either side of the centre, track level, thread just taut."""
        x0 = rng.uniform(*self.start_range) * rng.choice((-1.0, 1.0))
        data.qpos[self._q[0]] = x0
        data.qpos[self._q[1]] = 0.0
        return self.geometry.level_tool_position

    def state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        return np.array(
            [
                data.qpos[self._q[0]],
                data.qvel[self._v[0]],
                data.qpos[self._q[1]],
                data.qvel[self._v[1]],
            ]
        )

    def set_state(self, model: mujoco.MjModel, data: mujoco.MjData, s: np.ndarray) -> None:
        data.qpos[self._q[0]], data.qvel[self._v[0]] = s[0], s[1]
        data.qpos[self._q[1]], data.qvel[self._v[1]] = s[2], s[3]
        return None

    def holding_tool(self, s: np.ndarray) -> np.ndarray:
        """The link taut at the track's tilt s[2]: the attached end's height, link above it."""
        g = self.geometry
        rise = (g.attached_end - g.pivot) * np.sin(float(s[2]))
        return self.workspace.clamp(g.level_tool_position + np.array([0.0, 0.0, rise]))

    def measure(self, poses: Poses) -> np.ndarray:
        """x: the car projected on the track axis; theta: the axis' rise (body x of `track`)."""
        p_track, q_track = poses["track"]
        p_car, _ = poses["car"]
        axis = quat_to_matrix(q_track)[:, 0]
        x = float(np.dot(np.asarray(p_car) - np.asarray(p_track), axis))
        theta = float(np.arcsin(np.clip(axis[2], -1.0, 1.0)))
        return np.array([x, np.nan, theta, np.nan])

    def reward(self, s: np.ndarray) -> float:
        return 0.0 if self.success(s) else -1.0

    def success(self, s: np.ndarray) -> bool:
        return bool(abs(s[0]) < CENTRED and abs(s[1]) < CENTRED)

    def expert_difference(self, s: np.ndarray) -> np.ndarray:
        return expert_difference(s)

    def overlay_point(self, data: mujoco.MjData, o: np.ndarray) -> np.ndarray:
        """World position of the car's centre at x = o[0] on the track as it lies now: where
        the viewer marks an observation (o_des) for a person."""
        track = data.body("track")
        return track.xpos + track.xmat.reshape(3, 3) @ np.array([float(o[0]), 0.0, CAR_HEIGHT])

    def overlay_axes(self, data: mujoco.MjData) -> np.ndarray:
        """(2, 3): the world direction in which each observed dim grows, for the viewer's
        correction arrows; x and xdot both along the track."""
        axis = data.body("track").xmat.reshape(3, 3)[:, 0].copy()
        return np.stack([axis, axis])
