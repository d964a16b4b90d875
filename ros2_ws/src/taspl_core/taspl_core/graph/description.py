"""The TaSPL node graph, described once as data.

`describe_graph` says which executables run, under which node names, with
which parameter files and overrides, for a task, teacher, mode and variant.
Two things read it: the `bringup` command of the pip set-up (through
`taspl_core.graph.supervisor`) and the launch file installed for ROS 2 Jazzy users
(`launch/taspl.launch.py`), so the two can never disagree.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import yaml

from taspl_core.method.settings import setting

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

    task: str = setting("car_balance", f"the task: {', '.join(TASKS)}")
    variant: str = setting(
        "nominal", "the task's variant (car: push, pivot_moved; puck: long_string)"
    )
    teacher: str = setting("oracle", f"who corrects: {', '.join(TEACHERS)}")
    mode: str = setting("teach", f"the learner's mode after exploring: {', '.join(MODES)}")
    robot: str = setting("sim", "sim (MuJoCo) or real (your drivers publish the same topics)")
    lockstep: bool = setting(True, "the simulator waits for each command (repeatable runs)")
    record: bool = setting(False, "record every topic of the loop to a bag")
    bag: str = setting("", "the bag's folder ('': bags/taspl_<date>_<time>)")
    seed: int = setting(0, "seeds the learner, the teacher and the simulator's starts")
    control_rate: float = setting(0.0, "Hz; 0 takes the task's own")
    checkpoint_dir: str = setting("checkpoints", "where policy.pt, dynamics.pt, episodes.csv go")
    load: str = setting("", "models to load from checkpoint_dir at start: policy, dynamics, both")
    episodes: int = setting(
        0, "stop after this many episodes, exploration's included (0: until Ctrl-C)"
    )
    explore_steps: int = setting(-1, "random steps that seed f first; -1: the learner's N_e")
    viewer: bool = setting(False, "open the MuJoCo viewer (needs a display)")
    viewer_bridge: bool = setting(
        False, "serve every topic live to Foxglove (viewer_bridge, ws://127.0.0.1:8765)"
    )
    network: bool = setting(
        False, "discover nodes on other hosts too (SUBNET); false keeps the graph on this host"
    )
    params_file: str = setting(
        "", "a ROS 2 parameters file for any node (keys: node names or /**), after bringup's"
    )
    set: str = setting(
        "", "overrides, applied last: node.param=value (value in YAML: 0.01, true, [a,b])"
    )
    nodes: str = setting(
        "", "start only these nodes (comma-separated, e.g. sim,tracker,cartesian_controller)"
    )

    @classmethod
    def helps(cls) -> dict[str, str]:
        """Each option's one line of why (its dataclass field's)."""
        return {f.name: f.metadata["why"] for f in fields(cls)}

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
        if self.params_file and not Path(self.params_file).is_file():
            raise ValueError(f"params_file {self.params_file}: no such file")
        self.overrides()  # says which entry is malformed

    def overrides(self) -> dict[str, dict[str, Any]]:
        """`set` as {node: {param: value}}."""
        out: dict[str, dict[str, Any]] = {}
        for entry in self.set.split():
            target, eq, text = entry.partition("=")
            node, dot, param = target.partition(".")
            if not (eq and dot and node and param):
                raise ValueError(f"set entry {entry!r}: write node.param=value")
            try:
                out.setdefault(node, {})[param] = _yaml_value(text)
            except yaml.YAMLError:
                raise ValueError(f"set entry {entry!r}: {text!r} is not a YAML value") from None
        return out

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


def _yaml_value(text: str) -> Any:
    """A --set value as YAML reads it, and numbers YAML 1.1 leaves as text (1e-6) too."""
    value = yaml.safe_load(text) if text else ""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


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
    user_files: tuple[Path, ...] = ()
    """The user's parameter files (`params_file`): after `parameters`, before `overrides`."""
    overrides: dict[str, Any] = field(default_factory=dict)
    """The user's `set` values for this node: applied last."""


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
    if opts.viewer_bridge:
        specs.append(node("taspl_core", "viewer_bridge", {**sim_time}))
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
    return _select(_with_user_parameters(specs, opts), opts.nodes)


def _with_user_parameters(specs: list[NodeSpec], opts: GraphOptions) -> list[NodeSpec]:
    """The user's `params_file` and `set` on top of each node's parameters."""
    overrides = opts.overrides()
    names = [spec.name for spec in specs]
    for node in overrides:
        _choose("node in set", node, tuple(names))
    user = (Path(opts.params_file).resolve(),) if opts.params_file else ()
    return [
        replace(spec, user_files=user, overrides=overrides.get(spec.name, {})) for spec in specs
    ]


def _select(specs: list[NodeSpec], nodes: str) -> list[NodeSpec]:
    if not nodes:
        return specs
    wanted = nodes.split(",")
    for name in wanted:
        _choose("node", name, tuple(spec.name for spec in specs))
    return [spec for spec in specs if spec.name in wanted]


DISCOVERY = "ROS_AUTOMATIC_DISCOVERY_RANGE"


def discovery_range(opts: GraphOptions, environ: dict[str, str]) -> str:
    """The graph's ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET with `network`, else the one the
    environment sets, else LOCALHOST (a stray graph on the LAN can neither see nor move it)."""
    if opts.network:
        return "SUBNET"
    return environ.get(DISCOVERY) or "LOCALHOST"


def unknown_overrides(specs: list[NodeSpec], declared: Callable[[NodeSpec], set[str]]) -> str:
    """The first `set` entry naming a parameter its node does not declare ('' if none):
    ROS would ignore it without a word. `declared(spec)`: the node's parameter names."""
    for spec in specs:
        if unknown := sorted(set(spec.overrides) - declared(spec) - {"use_sim_time"}):
            return f"{spec.name} has no parameter {unknown[0]!r} (see {spec.executable} --help)"
    return ""


def params_yaml(node_name: str, parameters: dict[str, Any]) -> str:
    """A ROS 2 parameters file for one node."""
    return yaml.safe_dump({node_name: {"ros__parameters": parameters}}, sort_keys=True)
