"""Every learning setting is defined once (a dataclass field with its default and why) and
read the same way by the learner, its YAML and `bench`; taspl_core's folders import only
the folders below them."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from taspl_core.method.learner_session import LearnerSettings, agent_from_parameters
from taspl_core.method.settings import (
    AgentConfig,
    NetConfig,
    as_type_of,
    flat_settings,
    from_flat,
    setting_names,
)
from taspl_core.method.task_spec import TaskSpec
from taspl_core.nodes.node_main import declare_settings, print_help
from taspl_core.robot.step_gate import ControllerSettings

PACKAGE = Path(__file__).parents[2] / "ros2_ws/src/taspl_core/taspl_core"
CONFIG = PACKAGE.parent / "config"
LAYERS = ["method", "envs", "algorithms", "bench", "robot", "bags", "graph", "nodes"]
"""Bottom to top: a folder may import its own and those before it (robot and bags need
only method; graph and nodes anything below)."""
ALLOWED = {
    "method": {"method"},
    "envs": {"method", "envs"},
    "algorithms": {"method", "envs", "algorithms"},
    "bench": {"method", "envs", "algorithms", "bench"},
    "robot": {"method", "robot"},
    "bags": {"method", "bags"},
    "graph": {"method", "envs", "algorithms", "robot", "bags", "graph"},
    "nodes": set(LAYERS),
}


@pytest.mark.parametrize("cfg", [AgentConfig(), LearnerSettings(), ControllerSettings()])
def test_every_setting_says_why(cfg) -> None:
    for name, _, why in flat_settings(cfg):
        assert why.strip(), f"{type(cfg).__name__}.{name} has no why"


def test_flat_names_are_the_learners_parameters_and_read_back() -> None:
    names = {name for name, _, _ in flat_settings(AgentConfig())}
    assert {"policy_lr", "policy_layers", "fdm_batch", "t_update", "explore_steps"} <= names
    cfg = from_flat(AgentConfig(), {"policy_lr": 0.01, "fdm_layers": [8, 8], "unknown": 1})
    assert cfg.policy == NetConfig((32, 32), 0.01, 32)
    assert cfg.fdm.layers == (8, 8) and isinstance(cfg.fdm.layers, tuple)
    assert from_flat(AgentConfig(), dict(flat_settings_values(AgentConfig()))) == AgentConfig()


def flat_settings_values(cfg) -> list[tuple[str, object]]:
    return [(name, value) for name, value, _ in flat_settings(cfg)]


def test_help_lists_every_parameter_with_its_default(capsys) -> None:
    print_help("learner", "learner: doc", (LearnerSettings(), AgentConfig()))
    out = capsys.readouterr().out
    for name, default, _ in flat_settings(AgentConfig()):
        assert f"  {name} = {default!r}" in out
    assert "  teacher_timeout = 0.5" in out


def _imported_folders(path: Path) -> set[str]:
    folders = set()
    for node in ast.walk(ast.parse(path.read_text())):
        names = []
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        for name in names:
            parts = name.split(".")
            if parts[0] == "taspl_core" and len(parts) > 1:
                folders.add(parts[1])
    return folders


@pytest.mark.parametrize("folder", LAYERS)
def test_a_folder_imports_only_those_below_it(folder: str) -> None:
    for path in sorted((PACKAGE / folder).glob("*.py")):
        extra = _imported_folders(path) - ALLOWED[folder]
        assert not extra, f"{path.relative_to(PACKAGE)} imports taspl_core.{sorted(extra)}"


def test_no_flat_module_is_left_and_no_two_modules_share_a_name() -> None:
    assert sorted(p.name for p in PACKAGE.glob("*.py")) == ["__init__.py"]
    names = [p.stem for p in PACKAGE.rglob("*.py") if p.stem != "__init__"]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def test_values_are_read_as_the_type_of_their_setting() -> None:
    cfg = from_flat(AgentConfig(), {"policy_lr": 1, "fdm_layers": [64.0, 64.0]})
    assert cfg.policy.lr == 1.0 and isinstance(cfg.policy.lr, float)
    assert cfg.fdm.layers == (64, 64) and all(isinstance(v, int) for v in cfg.fdm.layers)
    with pytest.raises(ValueError, match="online_fdm_in_teach is true or false"):
        from_flat(AgentConfig(), {"online_fdm_in_teach": "no"})
    with pytest.raises(ValueError, match="t_update is a whole number"):
        from_flat(AgentConfig(), {"t_update": 2.5})


def test_the_learner_yaml_holds_only_settings_and_a_typo_is_refused() -> None:
    names = setting_names(LearnerSettings(), AgentConfig())
    for path in sorted(CONFIG.glob("learner*.yaml")):
        keys = set(yaml.safe_load(path.read_text())["learner"]["ros__parameters"])
        assert keys <= names, f"{path.name}: {sorted(keys - names)} are no settings"
    spec = TaskSpec("toy", ("x", "v"), (0, 1), 3, (0.1, 0.1), (1.0, 1.0))
    scales = {"state_scale": [1.0, 1.0], "delta_scale": [0.1, 0.1]}
    with pytest.raises(ValueError, match=r"unknown learner settings \['fdm_updates_per_step'\]"):
        agent_from_parameters(spec, scales | {"fdm_updates_per_step": 1})
    agent = agent_from_parameters(spec, scales | {"policy_lr": 0.01, "explore_steps": 0})
    assert agent.cfg.policy.lr == 0.01 and agent.mode == "teach"


def test_a_node_takes_a_whole_number_for_a_float_parameter() -> None:
    """Parameters are typed by their dataclass field, so a YAML 5 for teacher_timeout (a
    float) is read as 5.0, as bench and retraining read it, not refused by rclpy."""
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    context = Context()
    rclpy.init(context=context, args=[])
    try:
        overrides = [Parameter("teacher_timeout", value=5), Parameter("state_scale", value=[1, 2])]
        node = Node("settings_probe", context=context, parameter_overrides=overrides)
        p = declare_settings(node, LearnerSettings())
        cfg = from_flat(LearnerSettings(), p)
        assert cfg.teacher_timeout == 5.0 and cfg.state_scale == (1.0, 2.0)
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


def test_the_library_imports_no_ros_outside_its_nodes() -> None:
    for path in sorted(PACKAGE.rglob("*.py")):
        if path.parent.name == "nodes":
            continue
        tree = ast.parse(path.read_text())
        roots = {
            name.split(".")[0]
            for node in ast.walk(tree)
            for name in (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
        }
        ros = roots & {"rclpy", "taspl_msgs", "rosidl_runtime_py", "std_msgs", "sensor_msgs"}
        assert not ros, f"{path.relative_to(PACKAGE)} imports {sorted(ros)}"


def test_nodes_are_thin_every_node_file_under_250_lines_the_learner_under_200() -> None:
    nodes = sorted(PACKAGE.parents[1].glob("*/*/nodes/*.py"))
    assert len(nodes) > 10
    lines = {p.relative_to(PACKAGE.parents[1]): len(p.read_text().splitlines()) for p in nodes}
    assert all(n < 250 for n in lines.values()), {str(p): n for p, n in lines.items() if n >= 250}
    assert lines[Path("taspl_core/taspl_core/nodes/learner.py")] < 200


@pytest.mark.parametrize(
    ("default", "value", "says"),
    [
        ([""], None, "has no value"),  # rclpy reads `name:=[]` as no value
        (0, float("inf"), "whole number"),
        (0, 2.5, "whole number"),
        (0.0, "fast", "is a number"),
        (0.0, [1.0], "is one value"),
        (True, 1, "true or false"),
    ],
)
def test_a_parameter_of_the_wrong_type_is_one_line_naming_it(default, value, says) -> None:
    with pytest.raises(ValueError, match=f"rate .*{says}|rate {says}"):
        as_type_of(default, value, "rate")


def test_parameters_take_the_type_of_their_default() -> None:
    assert as_type_of(0.0, 25, "rate") == 25.0 and isinstance(as_type_of(0.0, 25, "r"), float)
    assert as_type_of(0, 3.0, "seed") == 3 and isinstance(as_type_of(0, 3.0, "s"), int)
    assert as_type_of((32, 32), [64.0], "layers") == (64,)
    assert as_type_of([0.0, 0.0], [1, 2], "xy") == [1.0, 2.0]
    assert as_type_of(["a"], "b", "keys") == ["b"]
