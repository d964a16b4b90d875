"""The thesis's Gymnasium tasks, their §5-2 modifications and their true dynamics.

Each modification changes a physics parameter of the real Gymnasium
environment (an attribute of the unwrapped env, or for LunarLander the module
constant its step reads); nothing is re-implemented. `--set KEY=VALUE` reaches
the same parameters. The true forward dynamics model steps a second copy of the
same environment from a given state, which is what the "true FDM" ablation and
the simulated teacher use.

Other packages add tasks through the entry-point group `taspl_core.bench_tasks`
(a function returning a GymTask that builds its own env): taspl_sim adds the
robot tasks `taspl/CarBalance-v0` and `taspl/ObjectPulling-v0`, so `bench`
runs them as it runs the classics, with no dependency of this package on it.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from importlib.metadata import entry_points
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d import lunar_lander

from taspl_core.envs.run_config import EnvDefaults
from taspl_core.method.settings import NetConfig, from_flat, setting_names
from taspl_core.method.task_spec import TaskSpec

ORIGINAL = "original"
"""The variant name of the unmodified environment."""


@dataclass(frozen=True)
class GymTask:
    """A Gymnasium environment as the library sees it.

    `params` are the physics parameters `--set` may change, with their defaults;
    `variants` are the thesis §5-2 modifications as parameter values.
    `state_scale` and `delta_scale` are the typical size of each state dim and
    of its one-step change; they normalise the networks' inputs and outputs.
    `dead_band` is, per state dim, the smallest difference between two next
    states the simulated teacher notices: about a quarter of the median spread
    of the next state over the actions for velocities, half of it for the
    positions they integrate into, so that a correction never asks to hold a
    velocity that it only failed to notice.
    """

    env_id: str
    spec: TaskSpec
    params: dict[str, float]
    variants: dict[str, tuple[str, dict[str, float]]]
    state_scale: tuple[float, ...]
    delta_scale: tuple[float, ...]
    dead_band: tuple[float, ...] = field(default_factory=tuple)
    action_levels: tuple[float, ...] = field(default_factory=tuple)
    """For a discretised continuous action: the value of each action index."""
    action_box: int = 0
    """Values of the env's native continuous action (0: it has none). The task then also
    runs with continuous actions (`TaskEnv(continuous=True)`), each in [-1, 1], scaled by
    `action_gain` as its discrete levels are."""
    action_gain: Callable[[dict[str, float]], float] | None = None
    """What one unit of action is in the env's own units, from the physics parameters
    (Pendulum: the torque limit times the actuator's sign); None: 1."""
    has_true_dynamics: bool = True
    make: Callable[[str, dict[str, float], bool], gym.Env] | None = None
    """Builds the env of (variant, params, continuous) itself, for tasks whose physics are
    fixed at construction (the robot tasks); its unwrapped env offers `task_spec` (the spec
    of that geometry and action space) and `true_dynamics(s, a)`."""
    make_expert: Callable[[Any], Callable[[np.ndarray], int | np.ndarray]] | None = None
    """The expert acting in a given TaskEnv, for tasks without a closed-form one."""
    make_teacher: Callable[..., Callable[[np.ndarray, int], np.ndarray]] | None = None
    """(env, original, TeacherConfig, rng) -> the task's own simulated teacher, in place of
    teachers.StateSpaceTeacher (the robot tasks: the graph's oracle)."""
    defaults: EnvDefaults | None = None
    """The task's EnvDefaults, for tasks not in ENV_DEFAULTS."""

    def __post_init__(self) -> None:
        if self.action_levels and self.action_gain is None:
            raise ValueError(f"{self.env_id}: action_levels need the action_gain that scales them")


def _cartpole_spec() -> TaskSpec:
    e_o = (0.02, 0.3, 0.02, 0.5)
    return TaskSpec(
        name="CartPole-v1",
        state_names=("x", "x_dot", "theta", "theta_dot"),
        observed=(0, 1, 2, 3),
        num_actions=2,
        e_o=e_o,
        weights=(0.0, 1 / e_o[1], 0.0, 1 / e_o[3]),
    )


def _mountaincar_spec() -> TaskSpec:
    e_o = (0.004, 0.004)
    return TaskSpec(
        name="MountainCar-v0",
        state_names=("position", "velocity"),
        observed=(0, 1),
        num_actions=3,
        e_o=e_o,
        weights=(0.0, 1 / e_o[1]),
    )


_PENDULUM_LEVELS = (-1.0, -0.5, 0.0, 0.5, 1.0)


def _pendulum_spec() -> TaskSpec:
    e_o = (0.05, 0.05, 2.0)
    return TaskSpec(
        name="Pendulum-v1",
        state_names=("cos_theta", "sin_theta", "theta_dot"),
        observed=(0, 1, 2),
        num_actions=len(_PENDULUM_LEVELS),
        e_o=e_o,
        weights=(0.0, 0.0, 1 / e_o[2]),
        action_values=tuple((v,) for v in _PENDULUM_LEVELS),
    )


def _pendulum_gain(params: dict[str, float]) -> float:
    return params["actuator_gain"] * params["max_torque"]


def _mountaincar_continuous_spec() -> TaskSpec:
    return replace(
        _mountaincar_spec(), name="MountainCarContinuous-v0", num_actions=0, action_dim=1
    )


def _lunar_continuous_spec() -> TaskSpec:
    return replace(_lunar_spec(), name="LunarLanderContinuous-v3", num_actions=0, action_dim=2)


def _acrobot_spec() -> TaskSpec:
    e_o = (0.05, 0.05, 0.05, 0.05, 1.5, 2.5)
    return TaskSpec(
        name="Acrobot-v1",
        state_names=("cos1", "sin1", "cos2", "sin2", "theta1_dot", "theta2_dot"),
        observed=(0, 1, 2, 3, 4, 5),
        num_actions=3,
        e_o=e_o,
        weights=(0.0, 0.0, 0.0, 0.0, 1 / e_o[4], 1 / e_o[5]),
    )


def _lunar_spec() -> TaskSpec:
    e_o = (0.01, 0.01, 0.05, 0.05, 0.02, 0.1, 0.5, 0.5)
    return TaskSpec(
        name="LunarLander-v3",
        state_names=("x", "y", "vx", "vy", "angle", "angular_velocity", "leg_l", "leg_r"),
        observed=(0, 1, 2, 3, 4, 5, 6, 7),
        num_actions=4,
        e_o=e_o,
        weights=(0.0, 0.0, 1 / e_o[2], 1 / e_o[3], 0.0, 1 / e_o[5], 0.0, 0.0),
    )


TASKS: dict[str, GymTask] = {
    "CartPole-v1": GymTask(
        env_id="CartPole-v1",
        spec=_cartpole_spec(),
        params={
            "masspole": 0.1,
            "masscart": 1.0,
            "length": 0.5,
            "force_mag": 10.0,
            "gravity": 9.8,
            "tau": 0.02,
        },
        variants={
            "mph": ("mass of the pole halved, m_p = 0.5", {"masspole": 0.05}),
            "mpd": ("mass of the pole doubled, m_p = 2", {"masspole": 0.2}),
            "mch": ("mass of the cart halved, m_c = 0.5", {"masscart": 0.5}),
            "mcd": ("mass of the cart doubled, m_c = 2", {"masscart": 2.0}),
            "lh": ("length of the pole halved, l = 0.5", {"length": 0.25}),
            "ld": ("length of the pole doubled, l = 2", {"length": 1.0}),
            "fh": ("force on the cart halved, f = 0.5", {"force_mag": 5.0}),
            "fd": ("force on the cart doubled, f = 2", {"force_mag": 20.0}),
            "fn": ("force on the cart negative, f = -1", {"force_mag": -10.0}),
        },
        state_scale=(1.0, 1.0, 0.1, 1.0),
        delta_scale=(0.02, 0.2, 0.02, 0.3),
        dead_band=(0.01, 0.1, 0.01, 0.15),
    ),
    "MountainCar-v0": GymTask(
        env_id="MountainCar-v0",
        spec=_mountaincar_spec(),
        params={"force": 0.001, "gravity": 0.0025},
        variants={"fn": ("force on the car negative, f = -1", {"force": -0.001})},
        state_scale=(0.5, 0.03),
        delta_scale=(0.02, 0.002),
        dead_band=(0.001, 0.0005),
    ),
    "Pendulum-v1": GymTask(
        env_id="Pendulum-v1",
        spec=_pendulum_spec(),
        params={
            "m": 1.0,
            "l": 1.0,
            "g": 10.0,
            "max_torque": 2.0,
            "max_speed": 8.0,
            "actuator_gain": 1.0,
        },
        variants={
            "mph": ("mass of the pole reduced, m_p = 0.75", {"m": 0.75}),
            "mpd": ("mass of the pole increased, m_p = 1.5", {"m": 1.5}),
            "fh": ("torque reduced, f = 0.75", {"max_torque": 1.5}),
            "fd": ("torque increased, f = 1.5", {"max_torque": 3.0}),
            "fn": ("torque negative, f = -1", {"actuator_gain": -1.0}),
        },
        state_scale=(0.7, 0.7, 3.0),
        delta_scale=(0.2, 0.2, 0.8),
        dead_band=(0.009, 0.012, 0.15),
        action_levels=_PENDULUM_LEVELS,
        action_box=1,
        action_gain=_pendulum_gain,
    ),
    "Acrobot-v1": GymTask(
        env_id="Acrobot-v1",
        spec=_acrobot_spec(),
        params={
            "LINK_MASS_1": 1.0,
            "LINK_MASS_2": 1.0,
            "LINK_LENGTH_1": 1.0,
            "LINK_LENGTH_2": 1.0,
            "torque": 1.0,
        },
        variants={
            "mh": (
                "mass of the links reduced, m1 = m2 = 0.75",
                {"LINK_MASS_1": 0.75, "LINK_MASS_2": 0.75},
            ),
            "mv1": (
                "mass of the links varied, m1 = 0.8, m2 = 1.2",
                {"LINK_MASS_1": 0.8, "LINK_MASS_2": 1.2},
            ),
            "mv2": (
                "mass of the links varied, m1 = 1.2, m2 = 0.8",
                {"LINK_MASS_1": 1.2, "LINK_MASS_2": 0.8},
            ),
            "fh": ("torque reduced, f = 0.75", {"torque": 0.75}),
            "fd": ("torque increased, f = 1.5", {"torque": 1.5}),
            "fn": ("torque negative, f = -1", {"torque": -1.0}),
        },
        state_scale=(0.7, 0.7, 0.7, 0.7, 2.0, 4.0),
        delta_scale=(0.2, 0.4, 0.4, 0.6, 1.0, 1.5),
        dead_band=(0.004, 0.011, 0.018, 0.026, 0.06, 0.15),
    ),
    "LunarLander-v3": GymTask(
        env_id="LunarLander-v3",
        spec=_lunar_spec(),
        params={
            "MAIN_ENGINE_POWER": 13.0,
            "SIDE_ENGINE_POWER": 0.6,
            "LEG_SPRING_TORQUE": 40.0,
            "INITIAL_RANDOM": 1000.0,
        },
        variants={
            "mh": ("main engine power reduced, f_MAIN = 10", {"MAIN_ENGINE_POWER": 10.0}),
            "md": ("main engine power increased, f_MAIN = 16", {"MAIN_ENGINE_POWER": 16.0}),
            "sh": ("side engine power reduced, f_SIDE = 0.4", {"SIDE_ENGINE_POWER": 0.4}),
            "sd": ("side engine power increased, f_SIDE = 0.9", {"SIDE_ENGINE_POWER": 0.9}),
            "sn": ("side engine power negative, f_SIDE = -0.6", {"SIDE_ENGINE_POWER": -0.6}),
        },
        state_scale=(0.3, 0.5, 0.5, 0.5, 0.3, 0.3, 0.5, 0.5),
        delta_scale=(0.01, 0.01, 0.02, 0.03, 0.01, 0.05, 0.1, 0.1),
        dead_band=(0.004, 0.004, 0.002, 0.005, 0.004, 0.005, 0.5, 0.5),
        has_true_dynamics=False,
    ),
}
# The twins with the envs' native continuous actions (thesis §4 names the discrete IIDM's
# limit; `AgentConfig.iidm` 'cem' searches their boxes): the same states, weights, scales and
# variants as the discrete twins.
TASKS["MountainCarContinuous-v0"] = replace(
    TASKS["MountainCar-v0"],
    env_id="MountainCarContinuous-v0",
    spec=_mountaincar_continuous_spec(),
    params={"power": 0.0015},
    variants={"fn": ("force on the car negative, f = -1", {"power": -0.0015})},
    action_box=1,
)
TASKS["LunarLanderContinuous-v3"] = replace(
    TASKS["LunarLander-v3"],
    env_id="LunarLanderContinuous-v3",
    spec=_lunar_continuous_spec(),
    action_box=2,
)


PLUGIN_GROUP = "taspl_core.bench_tasks"


@functools.cache
def plugin_names() -> tuple[str, ...]:
    """The environments other installed packages register (not loaded)."""
    return tuple(sorted(ep.name for ep in entry_points(group=PLUGIN_GROUP)))


def env_names() -> list[str]:
    return [*TASKS, *plugin_names()]


@functools.cache
def _load_plugin(env: str) -> GymTask:
    (ep,) = (ep for ep in entry_points(group=PLUGIN_GROUP) if ep.name == env)
    try:
        task = ep.load()()
    except Exception as err:  # whatever a plugin raises, say which one and why
        raise ValueError(f"environment {env!r} ({ep.value}) could not be loaded: {err}") from err
    if task.env_id != env:
        raise ValueError(f"{ep.value} registers {env!r} but builds {task.env_id!r}")
    return task


def get_task(env: str) -> GymTask:
    """The task named `env` (a plugin's is loaded on first use); a clear error listing the
    valid names otherwise."""
    if env in TASKS:
        return TASKS[env]
    if env not in plugin_names():
        raise ValueError(f"unknown environment {env!r}; valid: {', '.join(env_names())}")
    return _load_plugin(env)


def resolve_params(
    env: str, variant: str = ORIGINAL, overrides: dict[str, float] | None = None
) -> dict[str, float]:
    """Physics parameters of `variant` of `env` with `overrides` (from --set) on top."""
    task = get_task(env)
    params = dict(task.params)
    if variant != ORIGINAL:
        if variant not in task.variants:
            raise ValueError(
                f"unknown variant {variant!r} for {env}; valid: "
                f"{', '.join([ORIGINAL, *task.variants])}"
            )
        params.update(task.variants[variant][1])
    for key, value in (overrides or {}).items():
        if key not in task.params:
            raise ValueError(
                f"unknown parameter {key!r} for {env}; valid: {', '.join(task.params)}"
            )
        params[key] = float(value)
    return params


def parse_sets(items: list[str] | None) -> dict[str, float]:
    """`["masspole=1.5", ...]` -> `{"masspole": 1.5}`; rejects malformed items."""
    out: dict[str, float] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--set expects KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = float(value)
        except ValueError as err:
            raise ValueError(f"--set {key}: {value!r} is not a number") from err
    return out


_CLASSIC_POLICY = NetConfig((32, 32), 0.005, 64)
_FDM_32 = NetConfig((32, 32), 0.0025, 32)

ENV_DEFAULTS: dict[str, EnvDefaults] = {
    # Thesis Table 5-1, with this project's run lengths and Table I's targets.
    "CartPole-v1": EnvDefaults(
        explore_steps=500,
        t_update=10,
        fdm=NetConfig((16, 16), 0.005, 16),
        policy=NetConfig((32, 32), 0.005, 32),
        teach_steps=1000,
        reuse_steps=500,
        target_return=500.0,
        variant_targets={
            "mph": 497.2,
            "mpd": 500.0,
            "mch": 495.8,
            "mcd": 493.0,
            "lh": 496.0,
            "ld": 476.9,
            "fh": 498.2,
            "fd": 500.0,
            "fn": 500.0,
        },
    ),
    "MountainCar-v0": EnvDefaults(
        explore_steps=1000,
        t_update=10,
        fdm=NetConfig((16, 16), 0.0025, 32),
        policy=_CLASSIC_POLICY,
        teach_steps=2000,
        reuse_steps=1500,
        target_return=-124.26,
        variant_targets={"fn": -129.31},
    ),
    "Pendulum-v1": EnvDefaults(
        explore_steps=500,
        t_update=10,
        fdm=_FDM_32,
        policy=_CLASSIC_POLICY,
        # At 3000 steps the seed-averaged curve was still rising (above -200 only from
        # step 2800); the teacher's attention has decayed by 6000 (222 corrections, not 209).
        teach_steps=6000,
        reuse_steps=600,
        # Table I's returns (-86.63; mph -61.66, mpd -121.88, fh -149.86, fd -74.12, fn -85.78)
        # beat the optimum of these five torque levels on the bench's starts, and the simulated
        # teacher's own policy (the expert's motion through each env's true model) is 3-104 %
        # from that optimum: a pupil cannot pass its teacher. The targets are 10 % from the
        # teacher's own return on the same starts (`pendulum_optimum --variant all`).
        target_return=-178.3,
        variant_targets={
            "mph": -128.7,
            "mpd": -232.5,
            "fh": -201.1,
            "fd": -209.8,
            "fn": -149.9,
        },
    ),
    "Acrobot-v1": EnvDefaults(
        explore_steps=500,
        t_update=10,
        fdm=_FDM_32,
        policy=NetConfig((128, 128), 0.005, 64),
        teach_steps=1500,
        reuse_steps=1000,
        target_return=-100.0,
    ),
    "LunarLander-v3": EnvDefaults(
        explore_steps=5000,
        t_update=10,
        fdm=NetConfig((64, 64), 0.0025, 32),
        policy=NetConfig((128, 128), 0.005, 64),
        teach_steps=2000,
        reuse_steps=1000,
        # With 2 episodes per seed the 10-seed mean swung by about ±80 between evaluation
        # points, more than the 25 between Table I's targets (docs/benchmarks.md).
        eval_episodes=10,
        explore_fit_updates=10_000,  # N_e is 5000 here: 64 passes, as Pendulum's and Acrobot's 1000
        # f fixed while taught (it still learns when reused): with f learning online, pi_o
        # acting through a moving f swung and collapsed (seed 6: -12 at step 800, -828 at the
        # end; both models worse than at their best); fixed, 10 seeds end at -81 on average, worst
        # -324 (docs/benchmarks.md), against -187 ± 230, worst -828.
        online_fdm_in_teach=False,
        target_return=-164.9,
        variant_targets={
            "mh": -189.31,
            "md": -179.45,
            "sh": -168.21,
            "sd": -169.77,
            "sn": -164.32,
        },
    ),
}


# The continuous twins learn as their discrete twins do, their IIDM the CEM. LunarLander's
# return is its discrete twin's (a throttled engine burns less fuel), so it keeps Table I's
# targets. MountainCarContinuous's is not (it pays 0.1 a^2 a step and earns 100 at the goal,
# not -1 a step): its targets are 10 % from the simulated teacher's own return on the
# bench's starts, as Pendulum's (92.1 original, 91.7 fn: docs/benchmarks.md, "Continuous
# actions").
ENV_DEFAULTS["MountainCarContinuous-v0"] = replace(
    ENV_DEFAULTS["MountainCar-v0"], iidm="cem", target_return=82.9, variant_targets={"fn": 82.5}
)
ENV_DEFAULTS["LunarLanderContinuous-v3"] = replace(ENV_DEFAULTS["LunarLander-v3"], iidm="cem")


def env_defaults(env: str, **overrides: object) -> EnvDefaults:
    """The run settings of `env` (Table 5-1 for the classics, a plugin task's own), with
    keyword overrides (e.g. teach_steps=300)."""
    defaults = ENV_DEFAULTS.get(env) or get_task(env).defaults
    if defaults is None:
        raise ValueError(f"environment {env!r} registers no EnvDefaults")
    if unknown := set(overrides) - setting_names(defaults):
        raise ValueError(f"unknown setting(s) {', '.join(sorted(unknown))} of {env}")
    return from_flat(defaults, overrides)


def _apply_params(env_id: str, unwrapped: gym.Env, params: dict[str, float]) -> None:
    """Write the physics parameters into the unwrapped env (and its derived constants)."""
    if env_id == "CartPole-v1":
        for key, value in params.items():
            setattr(unwrapped, key, value)
        unwrapped.total_mass = unwrapped.masspole + unwrapped.masscart
        unwrapped.polemass_length = unwrapped.masspole * unwrapped.length
    elif env_id == "Acrobot-v1":
        for key, value in params.items():
            if key == "torque":
                unwrapped.AVAIL_TORQUE = [-value, 0.0, value]
            else:
                setattr(unwrapped, key, value)
    elif env_id in ("MountainCar-v0", "MountainCarContinuous-v0", "Pendulum-v1"):
        for key, value in params.items():
            if key != "actuator_gain":
                setattr(unwrapped, key, value)


@contextlib.contextmanager
def _lunar_constants(params: dict[str, float]) -> Iterator[None]:
    """LunarLander reads its engine powers from module constants: set them for one call."""
    saved = {key: getattr(lunar_lander, key) for key in params}
    try:
        for key, value in params.items():
            setattr(lunar_lander, key, value)
        yield
    finally:
        for key, value in saved.items():
            setattr(lunar_lander, key, value)


class TaskEnv:
    """A Gymnasium env with changed physics, float64 states and indexed discrete actions
    or continuous ones in [-1, 1] (`continuous`: True the task's action box, False its
    discrete set, None whichever the task is registered with)."""

    def __init__(
        self,
        env: str,
        variant: str = ORIGINAL,
        overrides: dict | None = None,
        continuous: bool | None = None,
    ):
        self.task = get_task(env)
        self.variant = variant
        self.params = resolve_params(env, variant, overrides)
        native = self.task.spec.continuous
        if continuous and not native and not self.task.action_box:
            raise ValueError(f"{env} has discrete actions only: no action box to search")
        if continuous is False and native:
            raise ValueError(f"{env} has continuous actions only: search its box (iidm 'cem')")
        if self.task.make is not None:
            self.env = self.task.make(variant, self.params, bool(continuous))
            # A robot task's spec is its geometry's own: n(s) asks for the string it has.
            self.spec = self.env.unwrapped.task_spec
        else:
            self.env = gym.make(self.task.env_id, disable_env_checker=True)
            _apply_params(self.task.env_id, self.env.unwrapped, self.params)
            self.spec = self.task.spec
            if continuous and not native:
                self.spec = self.spec.with_continuous_actions(self.task.action_box)
        gain = self.task.action_gain
        self._gain = 1.0 if gain is None else gain(self.params)
        self.unwrapped = self.env.unwrapped
        self.episode_metric = float("nan")
        """The task's own measure of the episode that just ended (robot tasks), else NaN."""

    def _context(self) -> contextlib.AbstractContextManager:
        if self.task.env_id.startswith("LunarLander"):
            return _lunar_constants(self.params)
        return contextlib.nullcontext()

    def env_action(self, a: int | np.ndarray) -> int | np.ndarray:
        """Action index, or continuous action in [-1, 1] -> what the Gymnasium env takes."""
        if self.spec.continuous:
            return np.asarray(a, dtype=np.float32).reshape(self.spec.action_dim) * self._gain
        if self.task.action_levels:
            return np.array([self._gain * self.task.action_levels[a]], dtype=np.float32)
        return int(a)

    def reset(self, seed: int | None = None) -> np.ndarray:
        with self._context():
            obs, _ = self.env.reset(seed=seed)
        return np.asarray(obs, dtype=np.float64)

    def step(self, a: int | np.ndarray) -> tuple[np.ndarray, float, bool, bool]:
        with self._context():
            obs, reward, terminated, truncated, info = self.env.step(self.env_action(a))
        self.episode_metric = float(info.get("episode_metric", np.nan))
        return np.asarray(obs, dtype=np.float64), float(reward), terminated, truncated

    def true_dynamics(self) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """The environment's own physics as an FDM: batched (s, a) -> s'."""
        if not self.task.has_true_dynamics:
            classics = [k for k, t in TASKS.items() if t.has_true_dynamics]
            valid = ", ".join([*classics, *plugin_names()])
            raise ValueError(
                f"{self.task.env_id} has no true FDM (Box2D worlds cannot be copied); "
                f"use one of: {valid}"
            )
        if self.task.make is not None:
            raw, spec = self.unwrapped.true_dynamics, self.spec
            return lambda s, a: spec.unwrap_next(s, raw(s, a))  # as f predicts angles
        return ClassicTrueDynamics(self)

    def close(self) -> None:
        self.env.close()


def _state_from_obs(env_id: str) -> Callable[[np.ndarray], np.ndarray]:
    if env_id == "Pendulum-v1":
        return lambda s: np.array([np.arctan2(s[1], s[0]), s[2]])
    if env_id == "Acrobot-v1":
        return lambda s: np.array([np.arctan2(s[1], s[0]), np.arctan2(s[3], s[2]), s[4], s[5]])
    return lambda s: np.array(s, dtype=np.float64)


class ClassicTrueDynamics:
    """True FDM: a private copy of the env, put in state s, stepped with action a."""

    def __init__(self, source: TaskEnv):
        self._source = source
        self._sim = gym.make(source.task.env_id, disable_env_checker=True).unwrapped
        _apply_params(source.task.env_id, self._sim, source.params)
        self._sim.reset(seed=0)
        self._to_state = _state_from_obs(source.task.env_id)

    def __call__(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        s = np.atleast_2d(s)
        spec = self._source.spec
        a = np.broadcast_to(np.asarray(a), (s.shape[0], *((spec.action_dim,) * spec.continuous)))
        out = np.empty_like(s, dtype=np.float64)
        for i in range(s.shape[0]):
            self._sim.state = self._to_state(s[i])
            if hasattr(self._sim, "steps_beyond_terminated"):
                self._sim.steps_beyond_terminated = None
            obs = self._sim.step(self._source.env_action(a[i] if spec.continuous else int(a[i])))[0]
            out[i] = obs
        return out
