"""Bad input injected into a live graph crashes nothing, moves nothing, and is counted.

The graph runs in real time (wall clock), as on a robot. Into it go
malformed corrections, NaN states, out-of-range step commands and bad joint
commands; then the tracker is frozen (SIGSTOP) so the state stream goes
stale. Every node stays up, the arm never gets a non-finite or out-of-limit
command, and each rejection shows in the status counters.
"""

from __future__ import annotations

import math
import os
import signal
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32

from taspl_core.robot import JOINT_LIMITS
from taspl_msgs.msg import Correction, LearnerStatus, StepCommand, TaskState

pytestmark = pytest.mark.graph


def _diag(msgs: list[DiagnosticArray], name: str) -> dict[str, str]:
    for msg in reversed(msgs):
        for status in msg.status:
            if status.name == name:
                return {kv.key: kv.value for kv in status.values}
    return {}


def _realtime_car(graph, tmp_path, *extra: str):
    """bringup of the car in real time, executing an untaught policy, no teacher."""
    return graph.spawn(
        [
            "bringup",
            *("--task", "car_balance", "--teacher", "none", "--mode", "execute"),
            *("--lockstep", "false", "--explore-steps", "0"),
            *("--checkpoint-dir", str(tmp_path / "ckpt")),
            *extra,
        ],
        name="bringup",
    )


def test_bad_input_in_a_live_graph(graph, tmp_path) -> None:
    # This test injects bad steps and joint commands itself: obey any publisher.
    trust_any = ("cartesian_controller.trusted_publishers=['*']", "sim.trusted_publishers=['*']")
    bringup = _realtime_car(graph, tmp_path, "--set", *trust_any)
    corrections = graph.publisher(Correction, "/taspl/correction")
    states = graph.publisher(TaskState, "/taspl/state")
    steps = graph.publisher(StepCommand, "/taspl/step")
    joints = graph.publisher(Float64MultiArray, "/forward_position_controller/commands")
    with (
        graph.subscription(LearnerStatus, "/taspl/status") as status,
        graph.subscription(DiagnosticArray, "/diagnostics") as diagnostics,
        graph.subscription(UInt32, "/sim/rejected_commands") as sim_rejected,
        graph.subscription(JointState, "/joint_states", qos_profile_sensor_data) as joint_states,
        graph.subscription(Float64MultiArray, "/forward_position_controller/commands") as commands,
    ):
        graph.wait_until(lambda: len(status) > 5, 90, "the learner acting in real time")
        for pub in (corrections, states, steps, joints):
            graph.wait_for_subscribers(pub)

        corrections.publish(Correction(h=[3, 0], source="fuzz"))
        corrections.publish(Correction(h=[1], source="fuzz"))
        states.publish(TaskState(s=[math.nan, 0.0, 0.0, 0.0], names=[], observed=[]))
        states.publish(TaskState(s=[1.0], names=[], observed=[]))
        steps.publish(StepCommand(action=99))
        steps.publish(StepCommand(action=0, delta=Vector3(x=math.nan)))
        joints.publish(Float64MultiArray(data=[0.0, 0.1, 0.2]))
        joints.publish(Float64MultiArray(data=[math.inf] * 7))
        joints.publish(Float64MultiArray(data=[3.0] * 7))

        graph.wait_until(lambda: status[-1].rejected >= 4, 20, "4 learner rejections")
        graph.wait_until(
            lambda: sim_rejected and sim_rejected[-1].data >= 3, 20, "3 sim rejections"
        )

        def controller_counts() -> int:
            d = _diag(diagnostics, "cartesian_controller")
            return int(d.get("bad_action", 0)) + int(d.get("bad_delta", 0))

        graph.wait_until(lambda: controller_counts() >= 2, 20, "2 controller rejections")

        tracker = next(p for p in _children(bringup.pid) if "tracker" in _cmdline(p))
        os.kill(tracker, signal.SIGSTOP)
        try:
            before = len(commands)
            graph.wait_until(
                lambda: _diag(diagnostics, "cartesian_controller").get("holding") == "true",
                20,
                "the controller holding on a stale stream",
            )
            time.sleep(1.0)
            sent_while_stale = len(commands) - before
        finally:
            os.kill(tracker, signal.SIGCONT)
        resumed = len(status), len(commands)
        try:
            graph.wait_until(
                lambda: _diag(diagnostics, "cartesian_controller").get("holding") == "false",
                20,
                "the controller tracking again",
            )
        except TimeoutError as exc:  # where the chain tracker -> learner -> controller broke
            raise TimeoutError(
                f"since SIGCONT: {len(status) - resumed[0]} learner statuses, "
                f"{len(commands) - resumed[1]} joint commands; controller "
                f"{_diag(diagnostics, 'cartesian_controller')}; tracker "
                f"{_diag(diagnostics, 'tracker')}\n{exc}"
            ) from None

    assert sent_while_stale <= 1, "the controller kept commanding from a stale stream"
    assert bringup.alive(), bringup.log()[-4000:]
    lower, upper = -JOINT_LIMITS, JOINT_LIMITS
    for msg in joint_states:
        q = np.asarray(msg.position)
        assert np.all(np.isfinite(q)) and np.all(q >= lower - 1e-6) and np.all(q <= upper + 1e-6)
    assert bringup.stop() == 0, bringup.log()[-4000:]


def _children(pid: int) -> list[int]:
    out = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    parent = int(f.read().rsplit(")", 1)[1].split()[1])
            except OSError:
                continue
            if parent == pid:
                out.append(int(entry))
    return out


def _cmdline(pid: int) -> str:
    with open(f"/proc/{pid}/cmdline", "rb") as f:
        return f.read().replace(b"\0", b" ").decode()


def _speeds(joint_states: list[JointState]) -> np.ndarray:
    """Each joint's fastest motion between successive joint states, rad/s of sim time."""
    t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in joint_states])
    q = np.array([m.position for m in joint_states])
    keep = np.diff(t) > 1e-6
    return (np.abs(np.diff(q, axis=0))[keep] / np.diff(t)[keep, None]).max(axis=0)


def test_a_stray_publisher_in_a_live_graph_moves_no_joint(graph, tmp_path) -> None:
    """A script on the graph's domain sends joint commands one radian off and steps at
    100 Hz (as the probes that moved A1 at 7x its limit did): while it publishes, the sim
    and the controller obey no one and the arm holds; when it goes, the loop goes on."""
    from taspl_core.robot import IiwaKinematics

    bringup = _realtime_car(graph, tmp_path)
    with (
        graph.subscription(LearnerStatus, "/taspl/status") as status,
        graph.subscription(DiagnosticArray, "/diagnostics") as diagnostics,
        graph.subscription(UInt32, "/sim/rejected_commands") as sim_rejected,
        graph.subscription(JointState, "/joint_states", qos_profile_sensor_data) as joint_states,
        graph.subscription(Float64MultiArray, "/forward_position_controller/commands") as sent,
    ):
        graph.wait_until(lambda: len(status) > 5, 90, "the learner acting in real time")
        joints = graph.publisher(Float64MultiArray, "/forward_position_controller/commands")
        steps = graph.publisher(StepCommand, "/taspl/step")
        graph.wait_for_subscribers(joints)
        graph.wait_for_subscribers(steps)
        q0 = np.array(joint_states[-1].position)
        first = len(joint_states)
        for _ in range(150):  # 1.5 s at 100 Hz
            joints.publish(Float64MultiArray(data=[q0[0] + 1.0, *q0[1:]]))
            steps.publish(StepCommand(action=4, delta=Vector3(z=0.02)))
            time.sleep(0.01)
        during = joint_states[first:]

        def untrusted() -> int:
            return int(_diag(diagnostics, "cartesian_controller").get("untrusted", 0))

        graph.wait_until(lambda: untrusted() > 100, 10, "the controller refusing the steps")
        assert sim_rejected and sim_rejected[-1].data > 100
        with graph._lock:
            graph.node.destroy_publisher(joints)
            graph.node.destroy_publisher(steps)
        graph.wait_until(
            lambda: "trusted publishers only again" in bringup.log(), 20, "the strays gone"
        )
        before = len(sent)
        graph.wait_until(lambda: len(sent) > before + 3, 20, "the controller commanding again")
    limits = IiwaKinematics().speed_limits
    assert np.all(_speeds(during) <= limits), np.degrees(_speeds(during))
    # A1, which the stray commands 1 rad off and the car task never moves, held; the other
    # joints may still finish the learner's last trusted step (the servo's lag).
    assert abs(during[-1].position[0] - q0[0]) < 0.01
    log = bringup.log()
    assert "holding: /forward_position_controller/commands has publishers this node" in log
    assert "holding: /taspl/step has publishers this node does not trust" in log
    assert bringup.stop() == 0, bringup.log()[-4000:]  # the log after the stop: who lingered


def test_after_a_stalled_simulator_resumes_commands_come_at_the_control_rate(
    graph, tmp_path
) -> None:
    """The simulator frozen for 3 s (SIGSTOP), then let go: its backlog of states must not
    turn into a burst of commands (17 in 0.34 s before the controller limited steps per
    second)."""
    bringup = _realtime_car(graph, tmp_path)
    arrivals: list[float] = []
    with graph.subscription(LearnerStatus, "/taspl/status") as status:
        graph.wait_until(lambda: len(status) > 5, 90, "the learner acting in real time")
        sub = graph.node.create_subscription(
            Float64MultiArray,
            "/forward_position_controller/commands",
            lambda _: arrivals.append(time.monotonic()),
            10,
        )
        sim = next(p for p in _children(bringup.pid) if "/taspl_sim/sim " in _cmdline(p))
        graph.wait_until(lambda: len(arrivals) > 3, 20, "commands at the normal rate")
        os.kill(sim, signal.SIGSTOP)
        time.sleep(3.0)
        resumed = time.monotonic()
        os.kill(sim, signal.SIGCONT)
        time.sleep(2.0)
        graph.node.destroy_subscription(sub)
    after = np.array([t for t in arrivals if t >= resumed])
    rate = 5.0  # the car's control rate
    assert len(after) >= 3, "the loop did not go on after the stall"
    window = after[after < after[0] + 1.0]
    assert len(window) <= rate + 2, np.diff(after)  # at most the control rate, plus jitter
    assert np.min(np.diff(after)) >= 0.5 / rate, np.diff(after)  # a burst was 20 ms apart
    assert bringup.stop() == 0, bringup.log()[-4000:]
