"""What every robot task provides to the world, the Gymnasium env, the sim node and the tracker."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping

import mujoco
import numpy as np

from taspl_core.method.task_spec import TaskSpec
from taspl_core.robot import Workspace
from taspl_core.robot.steps import StepBox

Poses = Mapping[str, tuple[np.ndarray, np.ndarray]]
"""Tracked body name -> (position (3,), quaternion w, x, y, z (4,)), as mocap gives them."""


class RobotTask(ABC):
    """One task in one variant: its MJCF, spec, action set, workspace, start, state and expert.

    The same object serves the simulator (`state` from MuJoCo's own values)
    and the tracker (`measure` from mocap poses only), so the two agree by
    construction and can be compared in tests.
    """

    name: str
    variant: str
    spec: TaskSpec
    actions: np.ndarray
    """(num_actions, 3): the end-effector displacement (m, world) of each action."""
    steps: StepBox
    """The continuous steps (`iidm: cem`): a box of d values mapped onto tool displacements."""
    workspace: Workspace
    tracked_bodies: tuple[str, ...]
    """MuJoCo bodies published as mocap poses; the tracker needs exactly these."""
    velocity_of: tuple[tuple[int, int], ...]
    """(dst, src): s[dst] is the time derivative of s[src]; the tracker estimates it."""
    episode_seconds: float
    control_rate: float = 20.0
    """Hz: the graph's default control rate (the thesis' 20 Hz; 25 physics steps of 2 ms)."""

    @property
    @abstractmethod
    def xml(self) -> str:
        """The complete MJCF scene."""

    @abstractmethod
    def bind(self, model: mujoco.MjModel) -> None:
        """Resolve joint / body ids in a model built from `xml`."""

    @abstractmethod
    def start(
        self, rng: np.random.Generator, model: mujoco.MjModel, data: mujoco.MjData
    ) -> np.ndarray:
        """Randomise the objects' start in `data`; return the tool position to start the arm at."""

    @abstractmethod
    def state(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The true state s from MuJoCo."""

    @abstractmethod
    def set_state(
        self, model: mujoco.MjModel, data: mujoco.MjData, s: np.ndarray
    ) -> np.ndarray | None:
        """Write s into `data` for the true FDM; return a tool position the arm must be moved to, or None."""

    def holding_tool(self, s: np.ndarray) -> np.ndarray | None:
        """Where the tool must be to hold the objects in state `s` in this geometry (a variant
        switched mid-episode moves the arm there at once); None: the arm stays where it is."""
        return None

    @abstractmethod
    def measure(self, poses: Poses) -> np.ndarray:
        """s from mocap poses alone, with NaN in the dims named as derivatives in `velocity_of`."""

    @abstractmethod
    def reward(self, s: np.ndarray) -> float:
        """The per-step reward of the thesis' metric."""

    @abstractmethod
    def success(self, s: np.ndarray) -> bool:
        """The episode's goal is reached (the episode terminates)."""

    @abstractmethod
    def expert_difference(self, s: np.ndarray) -> np.ndarray:
        """What a person who sees o would want: desired o minus o, one entry per observed dim."""

    def expert_direction(self, s: np.ndarray, dead_band: np.ndarray | float = 0.0) -> np.ndarray:
        """h in {-1, 0, +1} per observed dim: the sign of the expert difference outside a dead band."""
        diff = self.expert_difference(s)
        return np.where(np.abs(diff) > dead_band, np.sign(diff), 0.0).astype(np.int8)


def quat_to_matrix(quat: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)
