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


def test_bad_input_in_a_live_graph(graph, tmp_path) -> None:
    bringup = graph.spawn(
        [
            "bringup",
            *("--task", "car_balance", "--teacher", "none", "--mode", "execute"),
            *("--lockstep", "false", "--explore-steps", "0"),
            *("--checkpoint-dir", str(tmp_path / "ckpt")),
        ],
        name="bringup",
    )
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
        graph.wait_until(
            lambda: _diag(diagnostics, "cartesian_controller").get("holding") == "false",
            20,
            "the controller tracking again",
        )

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
