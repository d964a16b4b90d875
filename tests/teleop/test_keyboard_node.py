"""The keyboard node driven through a pseudo-terminal: corrections out, terminal restored."""

from __future__ import annotations

import signal
import sys
import termios

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import QoSProfile
from std_msgs.msg import Int32

from taspl_msgs.msg import Correction, TaskState
from tests.teleop.helpers import PtyProcess, send_counted, state, wait_status

pytestmark = pytest.mark.graph

FAST_STATUS = ["--ros-args", "-p", "status_period_s:=0.1"]


def start(graph, *args: str) -> PtyProcess:
    proc = PtyProcess(graph, ["keyboard", *FAST_STATUS, *args], "keyboard")
    proc.wait_for_log("TaSPL keyboard teacher")
    return proc


def next_correction(graph, corrections: list[Correction], seen: int) -> Correction:
    graph.wait_until(lambda: len(corrections) > seen, 20, f"correction #{seen + 1}")
    return corrections[seen]


def test_keys_become_corrections_and_the_terminal_is_restored(graph) -> None:
    proc = start(graph)
    try:
        states = graph.publisher(TaskState, "/taspl/state")
        viewer = graph.publisher(Int32, "/taspl/viewer_key", QoSProfile(depth=10))
        with (
            graph.subscription(Correction, "/taspl/correction") as corrections,
            graph.subscription(DiagnosticArray, "/diagnostics") as diags,
        ):
            graph.wait_for_subscribers(states)
            graph.wait_for_subscribers(viewer)
            wait_status(graph, diags, "keyboard", "terminal", "true")
            assert not termios.tcgetattr(proc.slave)[3] & termios.ECHO  # raw while it runs

            # The first state names the dims in the help; repeated until the node has it
            # (a best-effort link may drop a sample sent before its reader matched).
            first_state = state(1, [0.1, 0.0, 0.0, 0.0])
            send_counted(
                graph, diags, "keyboard", "states", lambda: states.publish(first_state), repeat=True
            )
            proc.wait_for_log("more right/d")

            # A tap on 'd': exactly one correction (+1 on dim 0), for the next state only.
            proc.type(b"d")
            wait_status(graph, diags, "keyboard", "keys", "1")
            states.publish(state(2, [0.1, 0.0, 0.0, 0.0]))
            first = next_correction(graph, corrections, 0)
            assert list(first.h) == [1, 0] and first.header.stamp.sec == 2
            assert first.source == "keyboard"
            no_key = state(3, [0.1, 0.0, 0.0, 0.0])  # nothing pressed: no correction
            send_counted(graph, diags, "keyboard", "states", lambda: states.publish(no_key))

            # The down arrow (an escape sequence): -1 on dim 1.
            proc.type(b"\x1b[B")
            wait_status(graph, diags, "keyboard", "keys", "2")
            states.publish(state(4, [0.1, 0.0, 0.0, 0.0]))
            second = next_correction(graph, corrections, 1)
            assert list(second.h) == [0, -1] and second.header.stamp.sec == 4

            # An unknown key: logged, counted, no correction.
            proc.type(b"z")
            wait_status(graph, diags, "keyboard", "unknown_keys", "1")
            proc.wait_for_log("key 'z' is not mapped")
            # A key from the MuJoCo viewer window (GLFW 263 = left arrow): -1 on dim 0.
            viewer.publish(Int32(data=263))
            wait_status(graph, diags, "keyboard", "keys", "4")
            states.publish(state(5, [0.1, 0.0, 0.0, 0.0]))
            third = next_correction(graph, corrections, 2)
            assert list(third.h) == [-1, 0] and third.header.stamp.sec == 5
            assert len(corrections) == 3
            wait_status(graph, diags, "keyboard", "corrections", "3")
        proc.signal(signal.SIGINT)
        assert proc.popen.wait(10) == 0, proc.log()
        assert termios.tcgetattr(proc.slave) == proc.initial_attrs
    finally:
        proc.stop()
        proc.close_pty()


CRASHING_KEYBOARD = f"""
import sys
from taspl_teleop.nodes import keyboard

def fault(*args, **kwargs):
    raise RuntimeError("injected fault")

keyboard.KeyboardTeleop.__init__ = fault
sys.exit(keyboard.main(["keyboard", *{list(FAST_STATUS)!r}]))
"""


@pytest.mark.parametrize("how", ["ctrl-d", "sigterm", "bad-keys", "crash"])
def test_terminal_left_as_found_on_every_exit(graph, how: str) -> None:
    proc = None
    raw_attrs = None
    try:
        if how == "bad-keys":
            # A key map that cannot be built: one line, exit 1, after the terminal went raw.
            proc = PtyProcess(graph, ["keyboard", *FAST_STATUS, "-p", "more_keys:=[a]"], "keyboard")
            assert proc.popen.wait(20) == 1
            assert "Traceback" not in proc.wait_for_log("1 'more' key sets but 3 'less' key sets")
        elif how == "crash":
            # A fault no input check foresaw (a RuntimeError as the node is made), after the
            # terminal went raw: a traceback, and the terminal still put back.
            proc = PtyProcess(graph, [sys.executable, "-c", CRASHING_KEYBOARD], "keyboard")
            assert proc.popen.wait(20) not in (0, None)
            proc.wait_for_log("RuntimeError: injected fault")
        else:
            # use_sim_time with no /clock at all: the terminal is still read (steady timer).
            proc = start(graph, "-p", "use_sim_time:=true")
            raw_attrs = termios.tcgetattr(proc.slave)
            if how == "ctrl-d":
                proc.type(b"\x04")
            else:
                proc.signal(signal.SIGTERM)
            assert proc.popen.wait(10) == 0, proc.log()
        assert termios.tcgetattr(proc.slave) == proc.initial_attrs
        if raw_attrs is not None:
            assert not raw_attrs[3] & termios.ICANON  # it was raw in between
    finally:
        if proc is not None:
            proc.stop()
            proc.close_pty()
