"""Benchmark: cartesian_controller compute per command (validation + clamp + DLS IK), median <= 1 ms.

Run with -s to see the figures: `python -m pytest -q -s tests/teleop/test_controller_benchmark.py`.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from taspl_core.robot import CartesianStepper
from taspl_core.robot.step_gate import StepGate
from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld

COMMANDS = 1000
PERIOD = 0.05


@pytest.mark.parametrize("task_name", ["car_balance", "object_pulling"])
def test_compute_per_command_median_under_a_millisecond(task_name: str) -> None:
    task = make_task(task_name)
    world = TaskWorld(task)
    world.reset(np.random.default_rng(0))
    gate = StepGate(CartesianStepper(task.workspace, PERIOD), task.actions, 1e9, 0.05, 1e-6)
    rng = np.random.default_rng(1)
    q, times = world.joint_positions(), []
    for i in range(COMMANDS):
        a = int(rng.integers(len(task.actions)))
        gate.joint_state(q, i * PERIOD)  # an ideal arm at its last command
        start = time.perf_counter()
        q = gate.step(a, task.actions[a], i * PERIOD).q
        times.append(time.perf_counter() - start)
    ms = 1e3 * np.array(times)
    print(
        f"\n{task_name}: {COMMANDS} commands, compute per command median {np.median(ms):.3f} ms, "
        f"p90 {np.percentile(ms, 90):.3f} ms, p99 {np.percentile(ms, 99):.3f} ms, "
        f"max {ms.max():.3f} ms"
    )
    assert np.median(ms) <= 1.0


@pytest.mark.graph
def test_step_to_joint_command_latency_through_the_node(graph) -> None:
    """StepCommand published -> Float64MultiArray received, over DDS through the node."""
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from taspl_core.robot import JOINT_NAMES
    from taspl_msgs.msg import StepCommand
    from tests.teleop.helpers import LOCKSTEP, send_counted, status

    task = make_task("car_balance")
    world = TaskWorld(task)
    world.reset(np.random.default_rng(0))
    # A generous watchdog: on a loaded machine a late joint state must not turn a latency
    # sample into a (correctly) refused step.
    proc = graph.spawn(
        [
            "cartesian_controller",
            "--ros-args",
            "-p",
            "status_period_s:=0.1",
            "-p",
            "stale_periods:=100.0",
        ]
    )
    proc.wait_for_log("cartesian controller")
    joints = graph.publisher(JointState, "/joint_states", LOCKSTEP)
    steps = graph.publisher(StepCommand, "/taspl/step")
    q = world.joint_positions()

    def joint_state() -> JointState:
        return JointState(name=list(JOINT_NAMES), position=q.tolist())

    with (
        graph.subscription(Float64MultiArray, "/forward_position_controller/commands") as cmds,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        graph.wait_for_subscribers(joints)
        graph.wait_for_subscribers(steps)
        send_counted(
            graph,
            diags,
            "cartesian_controller",
            "joint_states",
            lambda: joints.publish(joint_state()),
            repeat=True,
        )
        rng = np.random.default_rng(2)
        latencies = []
        for i in range(300):
            a = int(rng.integers(len(task.actions)))
            d = task.actions[a]
            joints.publish(joint_state())  # an ideal arm: where it was last told to be
            start = time.perf_counter()
            steps.publish(StepCommand(action=a, delta=Vector3(x=d[0], y=d[1], z=d[2])))
            deadline = start + 10.0
            while len(cmds) <= i and time.perf_counter() < deadline:
                time.sleep(1e-3)  # finer than graph.wait_until's 20 ms polling, not busy
            latencies.append(time.perf_counter() - start)
            assert len(cmds) > i, f"no joint command for step {i + 1}"
            q = np.array(cmds[i].data)
        graph.wait_until(
            lambda: status(diags, "cartesian_controller").get("commands") == "300", 10, "status"
        )
        node_median = status(diags, "cartesian_controller")["compute_ms_median"]
    ms = 1e3 * np.array(latencies)
    print(
        f"\nstep -> joint command through the node (300 steps): median {np.median(ms):.2f} ms, "
        f"p99 {np.percentile(ms, 99):.2f} ms; node's own compute median {node_median} ms"
    )
    assert float(node_median) <= 1.0
    assert np.median(ms) <= 20.0
