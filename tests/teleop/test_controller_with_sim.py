"""cartesian_controller against the real `sim` node in lockstep: the tool moves by the steps."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import Vector3
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from taspl_core.robot import JOINT_NAMES, IiwaKinematics
from taspl_msgs.msg import StepCommand
from taspl_sim.tasks.registry import make_task
from tests.rosgraph import TRUST_ANY
from tests.teleop.helpers import LOCKSTEP

pytestmark = pytest.mark.graph

KIN = IiwaKinematics()


def tool_z(msg: JointState) -> np.ndarray:
    q = dict(zip(msg.name, msg.position, strict=True))
    return KIN.fk(np.array([q[n] for n in JOINT_NAMES])).position


def test_steps_through_the_sim_move_its_tool_and_stop_at_the_workspace(graph) -> None:
    task = make_task("car_balance")
    with (
        graph.subscription(JointState, "/joint_states", LOCKSTEP) as joints,
        graph.subscription(Clock, "/clock", LOCKSTEP) as clock,
    ):
        sim = graph.spawn(["sim", "--ros-args", "-p", "task:=car_balance", "-p", "seed:=0"])
        sim.wait_for_log("lockstep mode")
        ctl = graph.spawn(
            ["cartesian_controller", "--ros-args", *TRUST_ANY, "-p", "use_sim_time:=true"]
        )
        ctl.wait_for_log("cartesian controller for car_balance")
        steps = graph.publisher(StepCommand, "/taspl/step")
        graph.wait_for_subscribers(steps)
        graph.wait_until(lambda: joints and clock, 20, "the sim's first state")
        start = tool_z(joints[-1])

        def sim_time() -> float:
            return max(c.clock.sec + 1e-9 * c.clock.nanosec for c in clock)

        def step(action: int) -> None:
            """One step; back once the sim's clock has moved on (not just more history)."""
            before = sim_time()
            d = task.actions[action]
            steps.publish(StepCommand(action=action, delta=Vector3(x=d[0], y=d[1], z=d[2])))
            graph.wait_until(lambda: sim_time() > before, 20, f"the sim to advance ({action})")

        for a in (4, 4, 1, 2, 2, 2):  # +2, +2, -1 cm on z, then three periods to settle
            step(a)
        np.testing.assert_allclose(tool_z(joints[-1]) - start, [0.0, 0.0, 0.03], atol=4e-3)
        for a in (4, 4, 4, 4, 4, 2, 2):  # 10 cm more would leave the workspace
            step(a)
        assert tool_z(joints[-1])[2] == pytest.approx(task.workspace.upper[2], abs=4e-3)
    assert sim.alive() and ctl.alive()
    assert "rejected joint command" not in sim.log()
