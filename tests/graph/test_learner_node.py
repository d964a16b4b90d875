"""The learner node over DDS: lockstep pairing with the teacher, bad input, services."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from ament_index_python.packages import get_package_share_directory
from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Header
from std_srvs.srv import SetBool, Trigger

from taspl_core.graph.learner_setup import learner_agent
from taspl_core.method.learner_session import LearnerSession, LearnerSettings
from taspl_core.robot.steps import CONTINUOUS_ACTION
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState
from taspl_msgs.srv import ModelIO, SetMode

pytestmark = pytest.mark.graph
LATCHED = QoSProfile(
    depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""As the tracker publishes /taspl/state in lockstep."""
CONFIG = Path(get_package_share_directory("taspl_core")) / "config"
NAMES = ["x", "xdot", "theta", "thetadot"]


def state(sec: int, s=(0.2, 0.0, 0.0, 0.0), names=NAMES) -> TaskState:
    return TaskState(header=Header(stamp=Time(sec=sec)), s=list(s), names=names, observed=[0, 1])


def correction(sec: int, h) -> Correction:
    return Correction(header=Header(stamp=Time(sec=sec)), h=list(h), source="test")


def matched(graph, states, corrections) -> None:
    """The learner reads the test's states and corrections and publishes its steps."""
    graph.wait_for_subscribers(states)
    graph.wait_for_subscribers(corrections)
    graph.wait_until(lambda: graph.node.count_publishers("/taspl/step") > 0, 20, "step pub")


def _learner(graph, *overrides: str):
    """A car learner from its installed parameter files, with `-p` `overrides`."""
    files = ("--params-file", str(CONFIG / "learner.yaml"))
    files += ("--params-file", str(CONFIG / "learner_car_balance.yaml"))
    return graph.spawn(
        ["learner", "--ros-args", *files, *(x for o in overrides for x in ("-p", o))]
    )


@pytest.fixture
def learner(graph, tmp_path: Path):
    proc = _learner(
        graph,
        "reset_service:=''",
        "explore_steps:=0",
        "wait_for_teacher:=true",
        "teacher_timeout:=1.0",
        f"checkpoint_dir:={tmp_path / 'ckpt'}",
    )
    proc.wait_for_log("learner ready")
    return proc


def test_lockstep_tick_waits_for_the_matching_correction(graph, learner, tmp_path: Path) -> None:
    states = graph.publisher(TaskState, "/taspl/state", LATCHED)
    corrections = graph.publisher(Correction, "/taspl/correction")
    assert graph.call(Trigger, "/learner/next_episode", Trigger.Request()).success
    with (
        graph.subscription(StepCommand, "/taspl/step") as steps,
        graph.subscription(Correction, "/taspl/correction_applied") as applied,
        graph.subscription(LearnerStatus, "/taspl/status") as status,
    ):
        matched(graph, states, corrections)
        states.publish(state(10))
        time.sleep(0.4)
        assert steps == [], "acted before the teacher answered"
        corrections.publish(correction(10, [1, 0]))
        graph.wait_until(lambda: len(steps) == 1, 10, "the step of tick 10")
        assert steps[0].header.stamp.sec == 10
        graph.wait_until(lambda: len(applied) == 1, 10, "the applied correction")
        assert list(applied[0].h) == [1, 0] and applied[0].source == "test"

        # A correction that arrives first is kept until its state comes.
        corrections.publish(correction(11, [0, 0]))
        time.sleep(0.2)
        states.publish(state(11))
        graph.wait_until(lambda: len(steps) == 2, 10, "the step of tick 11")

        # No correction at all: the learner acts after teacher_timeout.
        states.publish(state(12))
        start = time.monotonic()
        graph.wait_until(lambda: len(steps) == 3, 10, "the step of tick 12")
        assert time.monotonic() - start >= 0.9

        graph.wait_until(lambda: status and status[-1].step == 3, 10, "status")
        assert status[-1].mode == "teach" and status[-1].rejected == 0
        assert all(0 <= s.action < 5 for s in steps)
        assert all(s.delta.x == 0.0 and s.delta.y == 0.0 for s in steps)


def test_pause_holds_a_lockstep_tick_and_end_episode_ends_it_now(graph, learner) -> None:
    states = graph.publisher(TaskState, "/taspl/state", LATCHED)
    corrections = graph.publisher(Correction, "/taspl/correction")
    refused = graph.call(Trigger, "/learner/end_episode", Trigger.Request())
    assert not refused.success and "no episode" in refused.message
    assert graph.call(Trigger, "/learner/next_episode", Trigger.Request()).success
    with (
        graph.subscription(StepCommand, "/taspl/step") as steps,
        graph.subscription(LearnerStatus, "/taspl/status") as status,
    ):
        matched(graph, states, corrections)
        states.publish(state(30))
        corrections.publish(correction(30, [1, 0]))
        graph.wait_until(lambda: len(steps) == 1, 10, "the step of tick 30")

        paused = graph.call(SetBool, "/learner/pause", SetBool.Request(data=True))
        assert paused.success and paused.message == "paused"
        graph.wait_until(lambda: status and status[-1].paused, 10, "LearnerStatus.paused")
        states.publish(state(31))
        time.sleep(1.5)  # longer than teacher_timeout: while paused the teacher is not late
        corrections.publish(correction(31, [0, 1]))
        time.sleep(0.3)
        assert len(steps) == 1, "stepped while paused"

        resumed = graph.call(SetBool, "/learner/pause", SetBool.Request(data=False))
        assert resumed.success and resumed.message == "resumed"
        graph.wait_until(lambda: len(steps) == 2, 10, "the held tick 31, acted on at resume")
        assert steps[1].header.stamp.sec == 31
        graph.wait_until(lambda: status[-1].episode_corrections == 2, 10, "both corrections")
        assert not status[-1].paused and status[-1].episode_step == 2

        # The end comes with the next state, as by time: no step of this episode lands in
        # the next one.
        ended = graph.call(Trigger, "/learner/end_episode", Trigger.Request())
        assert ended.success and "episode 0 ends at the next state" in ended.message
        time.sleep(0.3)
        assert status[-1].episode == 0
        states.publish(state(32))
        corrections.publish(correction(32, [1, 0]))
        graph.wait_until(lambda: status[-1].episode == 1, 10, "episode 1")
        assert len(steps) == 2  # state 32 ended the episode: no step for it
        # the status between episodes is stamped like the state the episode ended at
        assert (status[-1].header.stamp.sec, status[-1].episode_step) == (32, 0)
    assert "episode 0 (teach): return" in learner.wait_for_log("episode 0 (teach)")


def test_bad_input_is_rejected_and_counted(graph, learner) -> None:
    states = graph.publisher(TaskState, "/taspl/state", LATCHED)
    corrections = graph.publisher(Correction, "/taspl/correction")
    graph.call(Trigger, "/learner/next_episode", Trigger.Request())
    with (
        graph.subscription(StepCommand, "/taspl/step") as steps,
        graph.subscription(LearnerStatus, "/taspl/status") as status,
    ):
        graph.wait_for_subscribers(states)
        graph.wait_for_subscribers(corrections)
        states.publish(state(20, s=(math.nan, 0.0, 0.0, 0.0)))
        states.publish(state(21, s=(0.1, 0.0)))
        states.publish(state(22, names=["a", "b", "c", "d"]))
        corrections.publish(correction(23, [2, 0]))
        corrections.publish(correction(23, [1, 0, 1]))
        states.publish(state(24))
        corrections.publish(correction(24, [0, -1]))
        graph.wait_until(lambda: len(steps) == 1, 10, "the one good tick")
        graph.wait_until(lambda: status and status[-1].rejected == 5, 10, "5 rejections counted")
    assert steps[0].header.stamp.sec == 24
    assert learner.alive()
    assert "rejected TaskState with NaN/inf" in learner.log()


def test_services_switch_mode_and_guard_models(graph, learner, tmp_path: Path) -> None:
    bad = graph.call(SetMode, "/learner/set_mode", SetMode.Request(mode="dance"))
    assert not bad.success and "valid: explore, teach, execute, relearn_dynamics" in bad.message
    assert graph.call(SetMode, "/learner/set_mode", SetMode.Request(mode="execute")).success

    saved = graph.call(ModelIO, "/learner/save_models", ModelIO.Request(path="", which="both"))
    assert saved.success, saved.message
    ckpt = tmp_path / "ckpt"
    assert (ckpt / "policy.pt").exists() and (ckpt / "dynamics.pt").exists()

    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "policy.pt").write_bytes(b"\x00garbage")
    failed = graph.call(
        ModelIO,
        "/learner/load_models",
        ModelIO.Request(path=str(tmp_path / "broken"), which="policy"),
    )
    assert not failed.success and "current models kept" in failed.message
    assert graph.call(
        ModelIO, "/learner/load_models", ModelIO.Request(path="", which="both")
    ).success
    assert learner.alive()

    assert learner.stop() == 0
    assert "saved" in learner.log()


def _folder(path: Path) -> dict[str, str | bytes]:
    """Every entry of a folder as it is on disk: a link's target, a file's bytes."""
    return {p.name: str(p.readlink()) if p.is_symlink() else p.read_bytes() for p in path.iterdir()}


def test_a_nan_checkpoint_is_refused_at_start_and_the_folder_left_as_it_was(
    graph, tmp_path: Path
) -> None:
    agent, _ = learner_agent("car_balance", "nominal", 0)
    ckpt = tmp_path / "ckpt"
    agent.save(ckpt)
    blob = torch.load(ckpt / "policy.pt", weights_only=True)
    next(v for v in blob["state_dict"].values() if v.ndim == 2)[0, 0] = float("nan")
    torch.save(blob, ckpt / "policy.pt")  # through the link, into policy-0001.pt
    before = _folder(ckpt)
    proc = _learner(graph, "load:=true", f"checkpoint_dir:={ckpt}")
    assert proc.popen.wait(30) == 1
    log = proc.log()
    assert "not starting: load refused" in log and "holds non-finite values" in log, log
    assert "Traceback" not in log
    assert _folder(ckpt) == before


def _pinned_ticks() -> list[tuple[tuple[float, ...], tuple[int, int]]]:
    """40 car states away from the centre (no episode ends) and a correction for each."""
    rng = np.random.default_rng(7)
    states = rng.uniform([0.05, -0.2, -0.1, -0.5], [0.3, 0.2, 0.1, 0.5], size=(40, 4))
    hs = rng.integers(-1, 2, size=(40, 2)) * (rng.random((40, 1)) < 0.5)
    return [(tuple(map(float, s)), tuple(map(int, h))) for s, h in zip(states, hs, strict=True)]


PINNED_ACTIONS = [
    1,
    1,
    1,
    1,
    1,
    1,
    1,
    1,
    1,
    2,
    4,
    1,
    1,
    1,
    1,
    1,
    1,
    1,
    2,
    1,
    4,
    3,
    3,
    0,
    4,
    1,
    4,
    4,
    3,
    0,
    4,
    3,
    4,
    4,
    1,
    2,
    3,
    3,
    3,
    4,
]
"""The learner's actions on _pinned_ticks() (seed 0, the car YAML): the agent's code pins them."""


def test_the_node_drives_the_one_agent_and_its_actions_are_pinned(
    graph, learner, tmp_path: Path
) -> None:
    """The learner node's actions on a fixed car episode are those of the library's agent
    fed the same ticks in-process, and both are pinned: a change in the agent moves both."""
    ticks = _pinned_ticks()
    states = graph.publisher(TaskState, "/taspl/state", LATCHED)
    corrections = graph.publisher(Correction, "/taspl/correction")
    assert graph.call(Trigger, "/learner/next_episode", Trigger.Request()).success
    with graph.subscription(StepCommand, "/taspl/step") as steps:
        graph.wait_for_subscribers(states)
        graph.wait_for_subscribers(corrections)
        for k, (s, h) in enumerate(ticks):
            corrections.publish(correction(100 + k, h))
            states.publish(state(100 + k, s=s))
            graph.wait_until(lambda k=k: len(steps) == k + 1, 10, f"the step of tick {k}")
    from_node = [int(m.action) for m in steps]

    agent, task = learner_agent("car_balance", overrides={"explore_steps": 0})
    run = LearnerSession(agent, task, LearnerSettings(checkpoint_dir=str(tmp_path / "inproc")))
    in_process = [run.tick(np.array(s), np.array(h, dtype=float)).action for s, h in ticks]
    assert from_node == in_process
    assert in_process == PINNED_ACTIONS


def test_with_iidm_cem_the_node_publishes_the_agents_continuous_steps(
    graph, tmp_path: Path
) -> None:
    """`iidm:=cem`: each step is StepCommand.CONTINUOUS with the CEM's own z step (steps no
    discrete action has), the same as the library agent's fed the same ticks."""
    proc = _learner(
        graph,
        "iidm:=cem",
        "reset_service:=''",
        "explore_steps:=0",
        "wait_for_teacher:=true",
        f"checkpoint_dir:={tmp_path / 'ckpt'}",
    )
    proc.wait_for_log("learner ready")
    ticks = _pinned_ticks()[:12]
    states = graph.publisher(TaskState, "/taspl/state", LATCHED)
    corrections = graph.publisher(Correction, "/taspl/correction")
    assert graph.call(Trigger, "/learner/next_episode", Trigger.Request()).success
    with graph.subscription(StepCommand, "/taspl/step") as steps:
        matched(graph, states, corrections)
        for k, (s, h) in enumerate(ticks):
            corrections.publish(correction(100 + k, h))
            states.publish(state(100 + k, s=s))
            graph.wait_until(lambda k=k: len(steps) == k + 1, 10, f"the step of tick {k}")
    assert {m.action for m in steps} == {StepCommand.CONTINUOUS} == {CONTINUOUS_ACTION}
    from_node = np.array([[m.delta.x, m.delta.y, m.delta.z] for m in steps])

    agent, task = learner_agent("car_balance", overrides={"explore_steps": 0, "iidm": "cem"})
    run = LearnerSession(agent, task, LearnerSettings(checkpoint_dir=str(tmp_path / "inproc")))
    chosen = [run.tick(np.array(s), np.array(h, dtype=float)).action for s, h in ticks]
    np.testing.assert_array_equal(from_node, task.steps.delta(np.array(chosen)))
    off_grid = [d for d in from_node[:, 2] if np.min(np.abs(task.actions[:, 2] - d)) > 1e-4]
    assert off_grid, from_node[:, 2]  # the first ticks saturate at the 2 cm limit
