"""The TaSPL node graph, described once as data.

`describe_graph` says which executables run, under which node names, with
which parameter files and overrides, for a task, teacher, mode and variant.
Two things read it: the `bringup` command of the pip set-up (through
`taspl_core.graph.supervisor`) and the launch file installed for ROS 2 Jazzy users
(`launch/taspl.launch.py`), so the two can never disagree.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml

TASKS = ("car_balance", "object_pulling")
VARIANTS = {
    "car_balance": ("nominal", "push", "pivot_moved"),
    "object_pulling": ("nominal", "long_string"),
}
TEACHERS = ("oracle", "keyboard", "joystick", "none")
MODES = ("explore", "teach", "execute", "relearn_dynamics")
ROBOTS = ("sim", "real")


@dataclass(frozen=True)
class GraphOptions:
    """Everything that changes the graph; each default is the demo's."""

    task: str = "car_balance"
    variant: str = "nominal"
    teacher: str = "oracle"
    mode: str = "teach"
    robot: str = "sim"
    lockstep: bool = True
    record: bool = False
    bag: str = ""
    seed: int = 0
    control_rate: float = 0.0
    """Hz; 0 takes the task's own (its `control_rate`)."""
    checkpoint_dir: str = "checkpoints"
    load: str = ""
    """Models to load from checkpoint_dir at start: policy, dynamics, both, or '' for none."""
    episodes: int = 0
    """The learner stops the graph after this many episodes, exploration's included (its
    start-up line says how many explore); 0 runs until Ctrl-C."""
    explore_steps: int = -1
    """Random steps that seed f before `mode` starts; -1 keeps the learner's configured N_e."""
    viewer: bool = False
    """Open the MuJoCo viewer (needs a display); its keys reach the keyboard teacher."""

    def __post_init__(self) -> None:
        _choose("task", self.task, TASKS)
        _choose(f"variant of {self.task}", self.variant, VARIANTS[self.task])
        _choose("teacher", self.teacher, TEACHERS)
        _choose("mode", self.mode, MODES)
        _choose("robot", self.robot, ROBOTS)
        if self.robot == "real" and self.lockstep:
            raise ValueError("lockstep needs the simulator: a real robot runs in real time")
        if self.control_rate < 0:
            raise ValueError(
                f"control_rate must be >= 0 (0: the task's own), got {self.control_rate}"
            )
        if self.load not in ("", "policy", "dynamics", "both"):
            raise ValueError(f"unknown load {self.load!r}; valid: policy, dynamics, both or ''")

    @classmethod
    def names(cls) -> list[str]:
        return [f.name for f in fields(cls)]

    def as_strings(self) -> dict[str, str]:
        """The options as launch arguments / command-line flags spell them."""
        return {
            f.name: str(v).lower() if isinstance(v := getattr(self, f.name), bool) else str(v)
            for f in fields(self)
        }

    @classmethod
    def from_strings(cls, values: dict[str, str]) -> GraphOptions:
        """Options from text (launch arguments, command-line flags), typed by the defaults."""
        defaults = cls()
        typed: dict[str, Any] = {}
        for name, text in values.items():
            kind = type(getattr(defaults, name))
            if kind is bool:
                if text.lower() not in ("true", "false", "1", "0"):
                    raise ValueError(f"{name} must be true or false, got {text!r}")
                typed[name] = text.lower() in ("true", "1")
            else:
                typed[name] = kind(text)
        return cls(**typed)


def _choose(what: str, value: str, valid: tuple[str, ...]) -> None:
    if value not in valid:
        raise ValueError(f"unknown {what} {value!r}; valid: {', '.join(valid)}")


@dataclass(frozen=True)
class NodeSpec:
    """One process of the graph, as `ros2 run` / launch_ros `Node` would start it."""

    package: str
    executable: str
    name: str
    parameters: dict[str, Any] = field(default_factory=dict)
    param_files: tuple[Path, ...] = ()
    interactive: bool = False
    arguments: tuple[str, ...] = ()


def describe_graph(
    opts: GraphOptions, share_dir: Callable[[str], Path], task_control_rate: float = 20.0
) -> list[NodeSpec]:
    """The nodes for `opts`, in start order (producers before consumers).

    `share_dir(pkg)` locates a package's share folder. Each node gets
    `config/<executable>.yaml` and then `config/<executable>_<task>.yaml` of its
    package, where they exist, then the overrides that follow from `opts`.
    `task_control_rate` is used when `opts.control_rate` is 0.
    """
    rate = opts.control_rate or task_control_rate
    task = {"task": opts.task, "variant": opts.variant}
    sim_time = {"use_sim_time": opts.robot == "sim" and opts.lockstep}

    def node(pkg: str, exe: str, params: dict[str, Any], interactive: bool = False) -> NodeSpec:
        config = share_dir(pkg) / "config"
        candidates = (config / f"{exe}.yaml", config / f"{exe}_{opts.task}.yaml")
        files = tuple(path for path in candidates if path.exists())
        return NodeSpec(pkg, exe, exe, params, files, interactive)

    specs = []
    if opts.record:
        specs.append(node("taspl_core", "recorder", {"output": opts.bag, **sim_time}))
    if opts.robot == "sim":
        sim_mode = "lockstep" if opts.lockstep else "realtime"
        specs.append(
            node(
                "taspl_sim",
                "sim",
                {
                    **task,
                    "mode": sim_mode,
                    "control_period_s": 1.0 / rate,
                    "seed": opts.seed,
                    "viewer": opts.viewer,
                },
            )
        )
    specs.append(
        node(
            "taspl_sim",
            "tracker",
            {**task, **sim_time, "control_period_s": 1.0 / rate, "reliable": opts.lockstep},
        )
    )
    specs.append(
        node(
            "taspl_core",
            "cartesian_controller",
            {**task, **sim_time, "control_rate": rate, "lockstep": opts.lockstep},
        )
    )
    if opts.teacher != "none":
        teacher_params: dict[str, Any] = dict(sim_time)
        if opts.teacher == "oracle":
            teacher_params |= {"seed": opts.seed, "lockstep": opts.lockstep}
        specs.append(
            node(
                "taspl_teleop", opts.teacher, teacher_params, interactive=opts.teacher == "keyboard"
            )
        )
    learner: dict[str, Any] = {
        **task,
        **sim_time,
        "control_rate": rate,
        "mode": opts.mode,
        "lockstep": opts.lockstep,
        "seed": opts.seed,
        "checkpoint_dir": opts.checkpoint_dir,
        "load": bool(opts.load),
        "load_which": opts.load or "both",
        "max_episodes": opts.episodes,
        "wait_for_teacher": opts.teacher == "oracle" and opts.lockstep,
        "wait_for_recorder": opts.record and opts.lockstep,
        "reset_service": "/sim/reset" if opts.robot == "sim" else "",
    }
    if opts.explore_steps >= 0:
        learner["explore_steps"] = opts.explore_steps
    specs.append(node("taspl_core", "learner", learner))
    return specs


def params_yaml(node_name: str, parameters: dict[str, Any]) -> str:
    """A ROS 2 parameters file for one node."""
    return yaml.safe_dump({node_name: {"ros__parameters": parameters}}, sort_keys=True)
