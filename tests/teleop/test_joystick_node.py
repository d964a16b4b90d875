"""The joystick node fed sensor_msgs/Joy: corrections only while enabled, dead zone kept."""

from __future__ import annotations

import os
import time

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import Joy

from taspl_msgs.msg import Correction, TaskState
from tests.teleop.helpers import send_counted, state, status, wait_status

pytestmark = pytest.mark.graph

ENABLE = [0, 0, 0, 0, 1]
RELEASED = [0, 0, 0, 0, 0]


class JoyDriver:
    """Sends Joy messages and states to a running joystick node, one at a time."""

    def __init__(self, graph, diags: list[DiagnosticArray]) -> None:
        self.graph, self.diags = graph, diags
        self.joy = graph.publisher(Joy, "joy")
        self.states = graph.publisher(TaskState, "/taspl/state")
        self.n_state = 0
        graph.wait_for_subscribers(self.joy)
        graph.wait_for_subscribers(self.states)
        # The first sample on a best-effort link can go before the reader matched: repeat it.
        self.send_joy([0.0, 0.0], RELEASED, repeat=True)
        self.send_state(repeat=True)

    def send_joy(self, axes: list[float], buttons: list[int], repeat: bool = False) -> None:
        msg = Joy(axes=axes, buttons=buttons)
        send_counted(
            self.graph, self.diags, "joystick", "joy_msgs", lambda: self.joy.publish(msg), repeat
        )

    def send_state(self, repeat: bool = False) -> int:
        self.n_state += 1
        msg = state(self.n_state, [0.1, 0.0, 0.0, 0.0])
        send_counted(
            self.graph, self.diags, "joystick", "states", lambda: self.states.publish(msg), repeat
        )
        return self.n_state

    def step(self, axes: list[float], buttons: list[int]) -> int:
        self.send_joy(axes, buttons)
        return self.send_state()


def test_joy_messages_to_corrections(graph) -> None:
    proc = graph.spawn(
        # joy_timeout_s is not under test here: long enough for a slow test step.
        [
            "joystick",
            "--ros-args",
            "-p",
            "use_evdev:=false",
            "-p",
            "status_period_s:=0.1",
            "-p",
            "joy_timeout_s:=10.0",
        ]
    )
    proc.wait_for_log("joystick teacher")
    with (
        graph.subscription(Correction, "/taspl/correction") as corrections,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        js = JoyDriver(graph, diags)
        js.step([-0.9, 0.9], RELEASED)  # stick pushed, deadman released: nothing
        js.step([-0.4, 0.45], ENABLE)  # enabled but inside the dead zone: nothing
        first = js.step([-0.9, 0.0], ENABLE)  # stick right (ROS joy: negative) -> +1 on dim 0
        graph.wait_until(lambda: corrections, 20, "the first correction")
        assert [list(c.h) for c in corrections] == [[1, 0]]
        assert corrections[0].header.stamp.sec == first
        assert corrections[0].source == "joystick"
        second = js.step([0.0, -0.8], ENABLE)  # stick down -> -1 on dim 1
        graph.wait_until(lambda: len(corrections) == 2, 20, "the second correction")
        assert list(corrections[1].h) == [0, -1] and corrections[1].header.stamp.sec == second
        # Bad input - too few buttons, too few axes, a NaN axis: rejected, counted, no motion.
        js.step([-0.9, 0.9], [0, 0, 0])
        js.step([-0.9], ENABLE)
        js.step([float("nan"), 0.9], ENABLE)
        wait_status(graph, diags, "joystick", "rejected_joy", "3")
        proc.wait_for_log("Joy message ignored")
        js.step([-0.9, 0.9], RELEASED)  # released again: nothing
        last = js.step([0.9, 0.9], ENABLE)
        graph.wait_until(lambda: len(corrections) == 3, 20, "the third correction")
        assert list(corrections[2].h) == [-1, 1] and corrections[2].header.stamp.sec == last
        wait_status(graph, diags, "joystick", "corrections", "3")
    assert proc.alive()


def test_a_joy_stream_that_went_quiet_counts_as_released(graph) -> None:
    proc = graph.spawn(
        [
            "joystick",
            "--ros-args",
            "-p",
            "use_evdev:=false",
            "-p",
            "status_period_s:=0.1",
            "-p",
            "joy_timeout_s:=1.5",
        ]
    )
    proc.wait_for_log("joystick teacher")
    with (
        graph.subscription(Correction, "/taspl/correction") as corrections,
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
    ):
        js = JoyDriver(graph, diags)
        js.send_joy([-0.9, 0.0], ENABLE)
        first = js.send_state()
        graph.wait_until(lambda: corrections, 20, "a correction while the stream is fresh")
        assert corrections[0].header.stamp.sec == first
        time.sleep(1.6)  # the last Joy message (button held) is now older than joy_timeout_s
        js.send_state()
        wait_status(graph, diags, "joystick", "enabled", "false")
        js.send_joy([-0.9, 0.0], ENABLE)
        fresh = js.send_state()
        graph.wait_until(lambda: len(corrections) == 2, 20, "a correction once it is fresh again")
        assert corrections[1].header.stamp.sec == fresh
        assert status(diags, "joystick")["rejected_joy"] == "0"


@pytest.mark.skipif(not os.access("/dev/uinput", os.W_OK), reason="needs a writable /dev/uinput")
def test_a_virtual_gamepad_read_through_evdev(graph) -> None:
    from evdev import AbsInfo, UInput, ecodes

    stick = AbsInfo(value=0, min=-32768, max=32767, fuzz=0, flat=0, resolution=0)
    caps = {
        ecodes.EV_ABS: [(ecodes.ABS_X, stick), (ecodes.ABS_Y, stick)],
        ecodes.EV_KEY: [
            ecodes.BTN_SOUTH,
            ecodes.BTN_EAST,
            ecodes.BTN_NORTH,
            ecodes.BTN_WEST,
            ecodes.BTN_TL,
        ],
    }
    with UInput(caps, name="taspl-test-pad") as pad:
        proc = graph.spawn(
            [
                "joystick",
                "--ros-args",
                "-p",
                "joy_topic:=unused_joy",
                "-p",
                "status_period_s:=0.1",
                "-p",
                "evdev_name:=taspl-test-pad",
                "-p",
                "reconnect_period_s:=0.2",
            ]
        )
        proc.wait_for_log("joystick 'taspl-test-pad'")
        states = graph.publisher(TaskState, "/taspl/state")
        with (
            graph.subscription(Correction, "/taspl/correction") as corrections,
            graph.subscription(DiagnosticArray, "/diagnostics") as diags,
        ):
            graph.wait_for_subscribers(states)
            n = 0

            def send_state() -> int:
                nonlocal n
                n += 1
                msg = state(n, [0.1, 0.0, 0.0, 0.0])
                send_counted(
                    graph, diags, "joystick", "states", lambda: states.publish(msg), repeat=n == 1
                )
                return n

            pad.write(ecodes.EV_ABS, ecodes.ABS_X, 32767)  # stick right, button released
            pad.syn()
            time.sleep(0.2)
            send_state()
            pad.write(ecodes.EV_KEY, ecodes.BTN_TL, 1)  # the deadman (button 4) held
            pad.syn()
            time.sleep(0.2)
            held = send_state()
            graph.wait_until(lambda: corrections, 20, "a correction while the button is held")
            assert [list(c.h) for c in corrections] == [[1, 0]]
            assert corrections[0].header.stamp.sec == held
            pad.write(ecodes.EV_KEY, ecodes.BTN_TL, 0)
            pad.syn()
            time.sleep(0.2)
            send_state()
            wait_status(graph, diags, "joystick", "enabled", "false")
            assert len(corrections) == 1


def test_session_buttons_call_the_learner_and_its_answers_are_printed(graph, tmp_path) -> None:
    from taspl_msgs.msg import LearnerStatus
    from tests.graph.test_learner_node import _learner

    ckpt = f"checkpoint_dir:={tmp_path / 'ckpt'}"
    learner = _learner(graph, "reset_service:=''", "explore_steps:=0", ckpt)
    learner.wait_for_log("learner ready")
    proc = graph.spawn(
        ["joystick", "--ros-args", "-p", "use_evdev:=false", "-p", "status_period_s:=0.1"]
    )
    proc.wait_for_log("button 7:  pause")
    start, back, save = [0] * 8, [0] * 8, [0] * 8
    start[7], back[6], save[3] = 1, 1, 1
    with (
        graph.subscription(DiagnosticArray, "/diagnostics") as diags,
        graph.subscription(LearnerStatus, "/taspl/status") as statuses,
    ):
        driver = JoyDriver(graph, diags)
        proc.wait_for_log("waiting for the learner on /taspl/status")
        driver.send_joy([0.0, 0.0], start)  # pressed: pause, whatever the deadman
        driver.send_joy([0.0, 0.0], start)  # held: nothing more
        graph.wait_until(lambda: statuses and statuses[-1].paused, 10, "paused")
        proc.wait_for_log("pause: paused")
        driver.send_joy([0.0, 0.0], RELEASED)
        driver.send_joy([0.0, 0.0], start)  # pressed again: resume
        graph.wait_until(lambda: not statuses[-1].paused, 10, "resumed")
        proc.wait_for_log("pause: resumed")
        driver.send_joy([0.0, 0.0], back)  # watch: execute
        graph.wait_until(lambda: statuses[-1].mode == "execute", 10, "mode execute")
        driver.send_joy([0.0, 0.0], RELEASED)
        driver.send_joy([0.0, 0.0], back)  # and back to the mode before
        graph.wait_until(lambda: statuses[-1].mode == "teach", 10, "mode teach")
        driver.send_joy([0.0, 0.0], save)
        proc.wait_for_log("save: saved")
    assert (tmp_path / "ckpt" / "policy.pt").exists()
    assert proc.log().count("pause: paused") == 1  # the held button acted once
