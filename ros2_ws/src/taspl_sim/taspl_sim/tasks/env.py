"""Plain-Python Gymnasium environments over the same MJCF and Cartesian step logic as the ROS graph.

`gymnasium.make("taspl/CarBalance-v0", variant="push")` or
`"taspl/ObjectPulling-v0"` (variant `long_string`); `continuous=True` takes the
task's continuous steps (a Box in [-1, 1]^d, robot.steps) in place of its discrete
ones. The observation is the full state s (the learner picks o = s[spec.observed]); `task_spec`,
`true_dynamics` (the TrueDynamics hook) and `expert_direction` are on the
unwrapped env, so `bench` runs these tasks exactly as the Gymnasium classics.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot.steps import task_spec
from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld

ENV_IDS = {"car_balance": "taspl/CarBalance-v0", "object_pulling": "taspl/ObjectPulling-v0"}


class RobotTaskEnv(gym.Env):
    """One robot task in one variant; one `step` is one control period."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str,
        variant: str = "nominal",
        control_period: float = 0.05,
        episode_seconds: float | None = None,
        render_mode: str | None = None,
        continuous: bool = False,
        **task_kwargs: Any,
    ) -> None:
        if episode_seconds is not None:
            task_kwargs["episode_seconds"] = episode_seconds
        self._task_kwargs = task_kwargs
        self.task = make_task(task, variant, **task_kwargs)
        self.world = TaskWorld(self.task, control_period, continuous)
        self.task_spec: TaskSpec = task_spec(self.task, continuous)
        self.variant = variant
        self.max_steps = round(self.task.episode_seconds / self.world.control_period)
        n = self.task_spec.state_dim
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), dtype=np.float64)
        self.action_space = (
            gym.spaces.Box(-1.0, 1.0, (self.task_spec.action_dim,), dtype=np.float64)
            if continuous
            else gym.spaces.Discrete(self.task_spec.num_actions)
        )
        self.render_mode = render_mode
        self._renderer = None
        self._steps = 0
        self._path: list[np.ndarray] = []

    @property
    def state(self) -> np.ndarray:
        return self.world.state()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        s = self.world.reset(self.np_random)
        self._steps = 0
        self._path = [s[:2].copy()]
        return s, self._info(s)

    def step(
        self, action: int | np.ndarray
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = np.asarray(action, dtype=float) if self.world.continuous else int(action)
        if not self.action_space.contains(a):
            raise ValueError(f"action {action} is not in {self.action_space}")
        s = self.world.step_action(a)
        self._steps += 1
        self._path.append(s[:2].copy())
        terminated = self.task.success(s)
        truncated = self._steps >= self.max_steps and not terminated
        info = self._info(s)
        if terminated or truncated:
            info["episode_metric"] = self.episode_metric()
        return s, self.task.reward(s), terminated, truncated, info

    def switch_variant(self, variant: str) -> np.ndarray:
        """The world changes under the robot mid-episode, no reset (TaskWorld.switched): what
        a learner that is not told must notice; returns the state (the objects as they were,
        the tool where the new geometry holds them). The geometry is the variant's own:
        geometry set at construction does not carry over."""
        self.close()  # a renderer of the old model
        geometry = {f.name for f in dataclasses.fields(self.task.geometry)}
        kwargs = {k: v for k, v in self._task_kwargs.items() if k not in geometry}
        self.task = make_task(self.task.name, variant, **kwargs)
        self.world = self.world.switched(self.task)
        self.task_spec, self.variant = task_spec(self.task, self.world.continuous), variant
        return self.world.state()

    def _info(self, s: np.ndarray) -> dict[str, Any]:
        return {
            "o": s[list(self.task_spec.observed)],
            "tool": self.world.tool_position(),
            "time": self.world.time,
        }

    def episode_metric(self) -> float:
        """Car: steps taken (the negative return); puck: Hausdorff distance to the reference, m."""
        metric = getattr(self.task, "episode_metric", None)
        return float(self._steps) if metric is None else metric(np.array(self._path))

    def true_dynamics(self, s: np.ndarray, a: np.ndarray) -> np.ndarray:
        """The TrueDynamics hook (see TaskWorld.true_dynamics)."""
        return self.world.true_dynamics(s, a)

    def expert_direction(self, s: np.ndarray, dead_band: float = 0.0) -> np.ndarray:
        return self.task.expert_direction(s, dead_band)

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        import mujoco

        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.world.model, 480, 640)
        self._renderer.update_scene(self.world.data)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class CarBalanceEnv(RobotTaskEnv):
    def __init__(self, variant: str = "nominal", **kwargs: Any) -> None:
        super().__init__("car_balance", variant, **kwargs)


class ObjectPullingEnv(RobotTaskEnv):
    def __init__(self, variant: str = "nominal", **kwargs: Any) -> None:
        super().__init__("object_pulling", variant, **kwargs)


def register() -> None:
    """Register the two ids with Gymnasium (idempotent)."""
    for cls, env_id in (
        (CarBalanceEnv, ENV_IDS["car_balance"]),
        (ObjectPullingEnv, ENV_IDS["object_pulling"]),
    ):
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=f"{__name__}:{cls.__name__}")
