"""Every executable turns an expected failure into one line and a non-zero exit.

Bad files, bad bags, bad arguments and bad parameters, as a user makes them;
never a traceback, never advice to turn a safety check off.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import torch

from taspl_core.graph.learner_setup import learner_agent

pytestmark = pytest.mark.graph


def _checkpoints(root: Path) -> dict[str, Path]:
    """Folders a user might --load from: truncated, foreign, pickled, NaN."""
    good = root / "good"
    learner_agent("car_balance", "nominal", 0)[0].save(good)
    made = {}
    for kind in ("truncated", "foreign", "pickle", "nan"):
        folder = root / kind
        folder.mkdir()
        (folder / "dynamics.pt").write_bytes((good / "dynamics.pt").read_bytes())
        policy = (good / "policy.pt").read_bytes()
        if kind == "truncated":
            (folder / "policy.pt").write_bytes(policy[: len(policy) // 3])
        elif kind == "foreign":
            torch.save({"weights": torch.zeros(3)}, folder / "policy.pt")
        elif kind == "pickle":
            torch.save(
                {"meta": {"kind": "policy"}, "state_dict": {}, "x": Path("/")}, folder / "policy.pt"
            )
        else:
            blob = torch.load(good / "policy.pt", weights_only=True)
            next(v for v in blob["state_dict"].values() if v.ndim == 2)[0, 0] = float("nan")
            torch.save(blob, folder / "policy.pt")
        made[kind] = folder
    return made


def _run(graph, cmd: list[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, env=graph.env, timeout=timeout)


@pytest.mark.parametrize("kind", ["truncated", "foreign", "pickle", "nan"])
def test_bringup_load_of_a_bad_checkpoint_is_one_line(graph, tmp_path: Path, kind: str) -> None:
    folder = _checkpoints(tmp_path)[kind]
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    run = _run(
        graph,
        ["bringup", "--teacher", "none", "--load", "both", "--episodes", "1",
         "--checkpoint-dir", str(folder)],
    )  # fmt: skip
    out = run.stdout + run.stderr
    assert run.returncode == 1, out[-2000:]
    refusal = [line for line in out.splitlines() if "not starting: load refused" in line]
    assert len(refusal) == 1 and str(folder / "policy.pt") in refusal[0], out[-2000:]
    assert "Traceback" not in out and "weights_only" not in out
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before


@pytest.mark.parametrize(
    ("cmd", "says"),
    [
        (["learner", "--ros-args", "-p", "task:=juggling"], "learner: unknown task 'juggling'"),
        (["sim", "--ros-args", "--params-file", "/no/such.yaml"], "sim: Failed to parse ROS"),
        (["cartesian_controller", "--ros-args", "-p", "x"], "cartesian_controller: Failed"),
        (["recorder", "--ros-args", "-p", "output:=/proc/no/bag"], "cannot record"),
        (["tracker", "--ros-args", "-p", "task:=juggling"], "tracker: unknown task"),
        # a whole number for a float parameter is that float: the task is the first refusal
        (["sim", "--ros-args", "-p", "mocap_rate_hz:=25", "-p", "task:=juggling"], "sim: unknown"),
        (["sim", "--ros-args", "-p", "mocap_rate_hz:=fast"], "mocap_rate_hz is a number, not"),
        (["tracker", "--ros-args", "-p", "control_period_s:=[1]"], "control_period_s is one value"),
        # rclpy's own parameter of the wrong type
        (["learner", "--ros-args", "-p", "use_sim_time:=5"], "learner: Trying to set parameter"),
        (["retrain", "/no/bag", "--task", "car_balance", "--out", "/tmp/x"], "cannot read bag"),
        (["bag_info", "/etc/passwd"], "bag_info: cannot read bag /etc/passwd"),
        (["bench", "--env", "CartPole-v1", "--quick", "--out", "/proc/x"], "cannot write to --out"),
        (["bringup", "--set", "learner.policy_lrr=1"], "learner has no parameter 'policy_lrr'"),
        (["bringup", "--params-file", "/no/such.yaml"], "params_file /no/such.yaml: no such file"),
        (["viewer_bridge", "--ros-args", "-p", "address:=0.0.0.0"], "set allow_network:=true"),
        (["viewer_bridge", "--ros-args", "-p", "port:=70000"], "port 70000 is not a TCP port"),
    ],
)
def test_bad_input_is_one_line_and_a_non_zero_exit(graph, cmd: list[str], says: str) -> None:
    run = _run(graph, cmd)
    out = run.stdout + run.stderr
    assert run.returncode != 0 and says in out, out[-2000:]
    assert "Traceback" not in out
    assert len([line for line in run.stderr.splitlines() if line.strip()]) <= 2, run.stderr


@pytest.mark.parametrize(
    "node",
    [
        "sim",
        "tracker",
        "cartesian_controller",
        "learner",
        "recorder",
        "viewer_bridge",
        "oracle",
        "keyboard",
        "joystick",
    ],
)
def test_every_nodes_help_lists_its_parameters_with_defaults_and_meaning(graph, node: str) -> None:
    from taspl_core.graph.description import NodeSpec
    from taspl_core.graph.node_params import node_parameters
    from taspl_core.nodes.bringup import declared_parameters, share_dir

    package = {"sim": "taspl_sim", "tracker": "taspl_sim", "oracle": "taspl_teleop"}.get(node)
    package = package or ("taspl_teleop" if node in ("keyboard", "joystick") else "taspl_core")
    config = share_dir(package) / "config" / f"{node}.yaml"
    spec = NodeSpec(package, node, node, param_files=(config,) if config.exists() else ())
    declared = declared_parameters(spec)
    run = _run(graph, [node, "--help"])
    assert run.returncode == 0 and "Parameters (ROS parameters; default, then why):" in run.stdout
    listed = {line.split(" = ")[0].strip() for line in run.stdout.splitlines() if " = " in line}
    assert declared and declared <= listed, sorted(declared - listed)
    if config.exists():  # the YAML's default is the one printed
        key, value = next(iter(node_parameters(package, node).items()))
        assert f"  {key} = {value!r}" in run.stdout
