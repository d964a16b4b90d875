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


def test_the_launch_file_shuts_the_graph_down_when_a_node_ends() -> None:
    """As bringup: each node's exit (the learner done, or a crash) is a Shutdown."""
    tree = ast.parse(LAUNCH_FILE.read_text())
    calls = {
        n.func.id
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)
    }
    assert {"OnProcessExit", "Shutdown", "RegisterEventHandler"} <= calls
    exit_handler = next(
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "OnProcessExit"
    )
    assert {k.arg for k in exit_handler.keywords} == {"target_action", "on_exit"}
    package_xml = (LAUNCH_FILE.parents[1] / "package.xml").read_text()
    assert "<exec_depend>launch_ros</exec_depend>" in package_xml


def test_the_launch_file_runs_and_stops_with_launchs_own_api(tmp_path: Path) -> None:
    """Where ros2/launch is installed (a Jazzy install; not the pip wheels here)."""
    launch = pytest.importorskip("launch", reason="ros2/launch is not installed (Jazzy only)")
    if not hasattr(launch, "LaunchService"):  # a folder named launch, not ros2/launch
        pytest.skip("ros2/launch is not installed (Jazzy only)")
    pytest.importorskip("launch_ros", reason="launch_ros is not installed (Jazzy only)")
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    service = launch.LaunchService()
    args = {"teacher": "oracle", "episodes": "1", "explore_steps": "10",
            "checkpoint_dir": str(tmp_path)}  # fmt: skip
    service.include_launch_description(
        launch.actions.IncludeLaunchDescription(
            PythonLaunchDescriptionSource(str(LAUNCH_FILE)), launch_arguments=args.items()
        )
    )
    assert service.run() == 0
    assert (tmp_path / "policy.pt").exists()  # the learner finished its episode and saved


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


def test_user_parameters_come_after_bringups_and_set_comes_last(tmp_path: Path) -> None:
    from taspl_core.graph.supervisor import node_command

    user = tmp_path / "lab.yaml"
    user.write_text("/**:\n  ros__parameters:\n    use_sim_time: false\n")
    opts = GraphOptions(
        params_file=str(user), set="learner.policy_lr=0.01 sim.mocap_namespace=/vrpn_mocap"
    )
    specs = describe_graph(opts, share(tmp_path))
    learner = specs[-1]
    assert learner.overrides == {"policy_lr": 0.01} and learner.user_files == (user,)
    cmd = node_command(learner, Path("/bin/learner"), tmp_path)
    files = [cmd[i + 1] for i, arg in enumerate(cmd) if arg == "--params-file"]
    assert files == [
        str(tmp_path / "taspl_core/config/learner.yaml"),
        str(tmp_path / "learner.yaml"),
        str(user),
        str(tmp_path / "learner.set.yaml"),
    ]
    assert yaml.safe_load(Path(files[-1]).read_text()) == {
        "learner": {"ros__parameters": {"policy_lr": 0.01}}
    }
    sim = next(s for s in specs if s.name == "sim")
    assert sim.overrides == {"mocap_namespace": "/vrpn_mocap"}


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"set": "learner"}, "write node.param=value"),
        ({"set": "learner.x=[1"}, "is not a YAML value"),
        ({"params_file": "/no/such.yaml"}, "no such file"),
    ],
)
def test_bad_user_parameters_are_one_clear_error(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        GraphOptions(**kwargs)


def test_set_and_nodes_name_nodes_of_the_graph_and_nodes_picks_a_host_s_share(
    tmp_path: Path,
) -> None:
    with pytest.raises(ValueError, match="unknown node in set 'recorder'; valid: sim, tracker"):
        describe_graph(GraphOptions(set="recorder.output=x"), share(tmp_path))
    robot_host = describe_graph(
        GraphOptions(nodes="sim,tracker,cartesian_controller"), share(tmp_path)
    )
    assert [s.name for s in robot_host] == ["sim", "tracker", "cartesian_controller"]
    with pytest.raises(ValueError, match="unknown node 'learnr'"):
        describe_graph(GraphOptions(nodes="learnr"), share(tmp_path))


def test_discovery_stays_on_this_host_unless_told() -> None:
    from taspl_core.graph.description import discovery_range

    assert discovery_range(GraphOptions(), {}) == "LOCALHOST"
    assert discovery_range(GraphOptions(), {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == "SUBNET"
    assert discovery_range(GraphOptions(network=True), {}) == "SUBNET"


def test_unknown_set_parameters_are_named(tmp_path: Path) -> None:
    from taspl_core.graph.description import unknown_overrides

    specs = describe_graph(GraphOptions(set="learner.policy_lrr=1"), share(tmp_path))
    assert unknown_overrides(specs, lambda spec: {"policy_lr"}) == (
        "learner has no parameter 'policy_lrr' (see learner --help)"
    )


def test_set_reads_numbers_yaml_11_leaves_as_text() -> None:
    assert GraphOptions(set="cartesian_controller.delta_tolerance_m=1e-6").overrides() == {
        "cartesian_controller": {"delta_tolerance_m": 1e-6}
    }
    assert GraphOptions(set="sim.mocap_namespace=/vrpn_mocap").overrides()["sim"] == {
        "mocap_namespace": "/vrpn_mocap"
    }


def test_the_lbr_stack_preset_names_its_topics_and_keeps_speed_headroom() -> None:
    from taspl_core.method.settings import setting_names
    from taspl_core.robot.step_gate import ControllerSettings

    preset = LAUNCH_FILE.parents[1] / "config" / "lbr_fri_ros2_stack.yaml"
    params = yaml.safe_load(preset.read_text())["cartesian_controller"]["ros__parameters"]
    assert params["command_topic"] == "/lbr/forward_position_controller/commands"
    assert params["joint_states_topic"] == "/lbr/joint_states"
    assert 0.0 < params["speed_scale"] <= 0.9
    assert set(params) <= setting_names(ControllerSettings())


def test_the_quick_demo_runs_the_same_story_with_a_quarter_of_the_episodes() -> None:
    from taspl_core.graph.demo_story import phases

    whole, quick = phases(), phases(0.25)
    assert [p.name for p in quick] == [p.name for p in whole]
    for short, full in zip(quick, whole, strict=True):
        assert short.options.episodes == max(2, round(full.options.episodes / 4)), short.name
        assert short.options.explore_steps == 400 and full.options.explore_steps == -1
        assert short.options.mode == full.options.mode and short.options.lockstep


def test_each_task_of_the_demo_reads_only_its_own_phases_so_tasks_run_side_by_side() -> None:
    from taspl_core.graph.demo_story import _teacher_phase, phases, task_chains

    plan = phases()
    chains = task_chains(plan)
    assert [[p.name for p in c] for c in chains] == [
        ["car_teach", "car_execute", "car_push", "car_pivot_moved"],
        ["puck_teach", "puck_long_string"],
    ]
    for chain in chains:
        earlier: set[str] = set()
        for phase in chain:
            reads = phase.copy_policy_from or (_teacher_phase(phase) if phase.options.load else "")
            assert not reads or reads in earlier, phase.name
            earlier.add(phase.name)


def test_a_failing_task_stops_the_one_beside_it_and_its_error_is_returned() -> None:
    import threading

    from taspl_core.graph.demo_story import _run_side_by_side, phases, task_chains

    chains, stop, ran = task_chains(phases()), threading.Event(), []

    def run_chain(chain, env, position) -> None:
        if position == 1:
            raise RuntimeError("phase puck_teach failed (status 1)")
        while not stop.wait(0.01):  # a graph that would run on: only the stop ends it
            pass
        ran.append(chain[0].name)

    envs = [{"ROS_DOMAIN_ID": "7"}, {"ROS_DOMAIN_ID": "8"}]
    failure = _run_side_by_side(run_chain, chains, envs, stop)
    assert isinstance(failure, RuntimeError) and "puck_teach failed" in str(failure)
    assert stop.is_set() and ran == ["car_teach"]


def test_the_second_task_never_takes_the_demos_own_domain() -> None:
    from taspl_core.graph.demo_story import _other_than

    pick = _other_than(3)
    picks = [pick() for _ in range(200)]
    assert 3 not in picks and set(picks) == set(range(1, 101)) - {3}
