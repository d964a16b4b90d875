"""The cartesian_controller process driving a MuJoCo-simulated iiwa held by the test."""

from __future__ import annotations

import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Vector3
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from taspl_core.robot import JOINT_NAMES, IiwaKinematics
from taspl_msgs.msg import StepCommand, TaskState
from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld
from tests.rosgraph import TRUST_ANY
from tests.teleop.helpers import LOCKSTEP, counter, send_counted, status, wait_status

pytestmark = pytest.mark.graph

KIN = IiwaKinematics()


class SimulatedArm:
    """The sim's part, in the test: joint states out, each joint command applied for one period."""

    def __init__(self, graph, diags: list[DiagnosticArray]) -> None:
        self.graph, self.diags = graph, diags
        self.world = TaskWorld(make_task("car_balance"))
        self.world.reset(np.random.default_rng(0))
        self.joints = graph.publisher(JointState, "/joint_states", LOCKSTEP)  # as the sim
        self.steps = graph.publisher(StepCommand, "/taspl/step")
        graph.wait_for_subscribers(self.joints)
        graph.wait_for_subscribers(self.steps)

    def tool(self) -> np.ndarray:
        return KIN.fk(self.world.joint_positions()).position

    def publish_joints(self) -> None:
        """Send the arm's joints until the controller has them (the link is best effort)."""
        msg = JointState(name=list(JOINT_NAMES), position=self.world.joint_positions().tolist())
        msg.header.stamp = self.graph.node.get_clock().now().to_msg()
        send_counted(
            self.graph,
            self.diags,
            "cartesian_controller",
            "joint_states",
            lambda: self.joints.publish(msg),
            repeat=True,
        )

    def step(self, commands: list[Float64MultiArray], action: int, delta: np.ndarray) -> bool:
        """One lockstep tick: fresh joints, a step; True if a command came and was applied."""
        self.publish_joints()
        before = len(commands)
        refused = sum(
            counter(self.diags, "cartesian_controller", k) for k in ("bad_action", "bad_delta")
        )
        self.steps.publish(
            StepCommand(action=action, delta=Vector3(x=delta[0], y=delta[1], z=delta[2]))
        )

        def answered() -> bool:
            now_refused = sum(
                counter(self.diags, "cartesian_controller", k) for k in ("bad_action", "bad_delta")
            )
            return len(commands) > before or now_refused > refused

        self.graph.wait_until(answered, 20, f"a command or a refusal for action {action}")
        if len(commands) == before:
            return False
        self.world.apply(np.array(commands[-1].data))
        self.world.advance()
        return True


def test_steps_move_the_simulated_tool_clamp_refuse_and_hold(graph) -> None:
    # The test is a real-time driver (joint states stamped by its clock, the watchdog on)
    # and steps it slowly (it waits for the controller's status between steps), so the
    # watchdog gets 20 periods (1 s): a slow test step is not a stale stream. (Lockstep
    # pairing by stamp: tests/teleop/test_cartesian_controller.py and the end-to-end tests.)
    proc = graph.spawn(
        [
            "cartesian_controller",
            "--ros-args",
            *TRUST_ANY,
            "-p",
            "lockstep:=false",
            "-p",
            "status_period_s:=0.05",
            "-p",
            "stale_periods:=20.0",
        ]
    )
    proc.wait_for_log("cartesian controller for car_balance")
    actions = make_task("car_balance").actions
    with (
        graph.subscription(Float64MultiArray, "/forward_position_controller/commands") as cmds,
        graph.subscription(PoseStamped, "/cartesian_motion_controller/target_frame") as targets,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        arm = SimulatedArm(graph, diags)
        p0 = arm.tool()
        # +2, +2, -1 cm on z, then three "stay" steps for the servos to settle.
        for a in (4, 4, 1, 2, 2, 2):
            assert arm.step(cmds, a, actions[a])
        assert all(len(c.data) == 7 for c in cmds)
        np.testing.assert_allclose(arm.tool() - p0, [0.0, 0.0, 0.03], atol=4e-3)
        assert targets[-1].header.frame_id == "world"
        assert targets[-1].pose.position.z == pytest.approx(p0[2] + 0.03, abs=1e-3)
        # A continuous step (a learner with iidm cem): -1.3 cm, which no action is.
        z = targets[-1].pose.position.z
        assert arm.step(cmds, StepCommand.CONTINUOUS, np.array([0.0, 0.0, -0.013]))
        assert targets[-1].pose.position.z == pytest.approx(z - 0.013, abs=1e-9)

        # Five more +2 cm steps would leave the workspace: the target stops at its top.
        upper = make_task("car_balance").workspace.upper[2]
        for a in (4, 4, 4, 4, 4, 2, 2):
            assert arm.step(cmds, a, actions[a])
        assert targets[-1].pose.position.z == pytest.approx(upper)
        assert arm.tool()[2] == pytest.approx(upper, abs=4e-3)
        graph.wait_until(
            lambda: counter(diags, "cartesian_controller", "clamped") >= 1, 20, "clamped steps"
        )
        assert status(diags, "cartesian_controller")["resyncs"] == "1"  # tracked, never lost

        # Bad steps: refused, counted, no command.
        n = len(cmds)
        assert not arm.step(cmds, 17, np.zeros(3))
        assert not arm.step(cmds, 4, np.array([0.0, 0.0, np.nan]))
        assert not arm.step(cmds, 4, np.array([0.0, 0.0, 0.3]))
        assert not arm.step(cmds, StepCommand.CONTINUOUS, np.array([0.0, 0.0, 0.03]))  # > 2 cm
        assert len(cmds) == n
        wait_status(graph, diags, "cartesian_controller", "bad_action", "1")
        wait_status(graph, diags, "cartesian_controller", "bad_delta", "3")
        proc.wait_for_log("step refused")

        # No step commands for a while: it holds (one line), sending nothing.
        wait_status(graph, diags, "cartesian_controller", "holding", "true")
        assert status(diags, "cartesian_controller")["hold_reason"] == "no step command"
        proc.wait_for_log("holding the arm where it is: no step command")
        assert len(cmds) == n

        # Joint states stop: a step waits for fresh ones instead of using stale state, and
        # is dropped when none come within the watchdog's limit.
        time.sleep(1.2)  # > 20 control periods since the last joint state
        arm.steps.publish(StepCommand(action=2, delta=Vector3()))
        proc.wait_for_log("step waits for fresh /joint_states")
        wait_status(graph, diags, "cartesian_controller", "hold_reason", "joint_states stale")
        wait_status(graph, diags, "cartesian_controller", "stale_state", "1")
        assert len(cmds) == n

        # Fresh joint states again: it restarts from the arm's measured pose (-1 cm from there).
        z_measured = arm.tool()[2]
        assert arm.step(cmds, 1, actions[1])
        assert targets[-1].pose.position.z == pytest.approx(min(upper, z_measured) - 0.01)
        wait_status(graph, diags, "cartesian_controller", "resyncs", "2")
        wait_status(graph, diags, "cartesian_controller", "commands", str(len(cmds)))
    assert proc.alive()


@pytest.mark.parametrize(
    ("exe", "ready", "msg_type", "topic", "key"),
    [
        (
            "cartesian_controller",
            "cartesian controller for",
            JointState,
            "/joint_states",
            "incompatible_joint_state_publishers",
        ),
        ("oracle", "oracle teacher", TaskState, "/taspl/state", "incompatible_state_publishers"),
    ],
)
def test_a_publisher_with_the_other_modes_qos_is_reported(
    graph, exe, ready, msg_type, topic, key
) -> None:
    """lockstep (the default) reads reliably; a sensor-data publisher never matches: say so."""
    proc = graph.spawn([exe, "--ros-args", "-p", "status_period_s:=0.1"])
    proc.wait_for_log(ready)
    with graph.subscription(DiagnosticArray, "/diagnostics") as diags:
        graph.publisher(msg_type, topic, qos_profile_sensor_data)
        proc.wait_for_log("QoS does not match")
        wait_status(graph, diags, exe, key, "1")
