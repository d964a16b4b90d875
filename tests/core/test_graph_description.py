"""The graph is described once; bring-up and launch files read that description."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
import yaml

from taspl_core.graph.description import GraphOptions, describe_graph, params_yaml

LAUNCH_FILE = Path(__file__).resolve().parents[2] / "ros2_ws/src/taspl_core/launch/taspl.launch.py"


def share(tmp_path: Path):
    (tmp_path / "taspl_core" / "config").mkdir(parents=True, exist_ok=True)
    (tmp_path / "taspl_core" / "config" / "learner.yaml").write_text("learner: {}\n")
    (tmp_path / "taspl_core" / "config" / "learner_object_pulling.yaml").write_text("x: {}\n")
    return lambda pkg: tmp_path / pkg


def test_default_graph_is_the_lockstep_oracle_teaching_loop(tmp_path: Path) -> None:
    specs = describe_graph(GraphOptions(), share(tmp_path))
    assert [s.executable for s in specs] == [
        "sim",
        "tracker",
        "cartesian_controller",
        "oracle",
        "learner",
    ]
    learner = specs[-1]
    assert learner.parameters["wait_for_teacher"] is True
    assert learner.parameters["wait_for_recorder"] is False
    assert learner.parameters["use_sim_time"] is True
    assert [p.name for p in learner.param_files] == ["learner.yaml"]


def test_options_shape_the_graph(tmp_path: Path) -> None:
    opts = GraphOptions(
        task="object_pulling", variant="long_string", teacher="keyboard", record=True, bag="b"
    )
    specs = describe_graph(opts, share(tmp_path))
    assert specs[0].executable == "recorder" and specs[0].parameters["output"] == "b"
    keyboard = next(s for s in specs if s.executable == "keyboard")
    assert keyboard.interactive
    assert next(s for s in specs if s.executable == "sim").parameters["variant"] == "long_string"
    learner = next(s for s in specs if s.executable == "learner")
    assert learner.parameters["wait_for_teacher"] is False
    assert learner.parameters["wait_for_recorder"] is True  # lockstep: nothing before the bag
    assert [p.name for p in learner.param_files] == ["learner.yaml", "learner_object_pulling.yaml"]

    real = describe_graph(
        GraphOptions(robot="real", lockstep=False, teacher="none"), share(tmp_path)
    )
    assert [s.executable for s in real] == ["tracker", "cartesian_controller", "learner"]
    assert all(s.parameters.get("use_sim_time") is False for s in real)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"task": "juggling"}, "valid: car_balance, object_pulling"),
        ({"variant": "long_string"}, "valid: nominal, push, pivot_moved"),
        ({"teacher": "telepathy"}, "valid: oracle, keyboard, joystick, none"),
        ({"mode": "sleep"}, "valid: explore, teach, execute, relearn_dynamics"),
        ({"robot": "real"}, "lockstep needs the simulator"),
    ],
)
def test_bad_options_name_the_valid_choices(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GraphOptions(**kwargs)


def test_options_round_trip_through_strings() -> None:
    opts = GraphOptions(task="object_pulling", variant="long_string", lockstep=False, robot="real")
    assert GraphOptions.from_strings(opts.as_strings()) == opts
    with pytest.raises(ValueError, match="record must be true or false"):
        GraphOptions.from_strings({"record": "maybe"})


def test_params_yaml_is_a_ros_parameters_file() -> None:
    text = params_yaml("learner", {"mode": "teach", "policy_layers": [32, 32], "load": False})
    assert yaml.safe_load(text) == {
        "learner": {"ros__parameters": {"mode": "teach", "policy_layers": [32, 32], "load": False}}
    }


def test_launch_file_reads_the_same_description() -> None:
    tree = ast.parse(LAUNCH_FILE.read_text())
    imported = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "taspl_core.graph.description"
        for alias in node.names
    }
    assert {"GraphOptions", "describe_graph"} <= imported
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions


def test_learner_options_pass_through(tmp_path: Path) -> None:
    opts = GraphOptions(mode="relearn_dynamics", teacher="none", load="policy", episodes=3)
    specs = describe_graph(opts, share(tmp_path), task_control_rate=5.0)
    learner = specs[-1].parameters
    assert learner["load"] is True and learner["load_which"] == "policy"
    assert learner["max_episodes"] == 3 and "explore_steps" not in learner
    assert learner["control_rate"] == 5.0
    assert specs[0].parameters["control_period_s"] == pytest.approx(0.2)
    fast = describe_graph(GraphOptions(control_rate=20.0, explore_steps=0), share(tmp_path), 5.0)
    assert fast[-1].parameters["control_rate"] == 20.0 and fast[-1].parameters["explore_steps"] == 0
    with pytest.raises(ValueError, match="valid: policy, dynamics, both"):
        GraphOptions(load="everything")
