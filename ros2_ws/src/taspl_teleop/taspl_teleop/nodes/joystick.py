"""joystick: corrections from a gamepad, read through evdev and/or the `joy` node.

Two inputs, the same mapping (config/joystick.yaml): the Linux device read
directly with evdev (no X, no SDL; replugging is survived), and
`sensor_msgs/Joy` on `joy` from the standard joy node. Like teleop_twist_joy
nothing happens unless the enable (deadman) button is held. On every
TaskState on /taspl/state the node maps the newest input of each source to h
(axis outside the dead zone -> sign) and, if any dim is non-zero, publishes
one Correction stamped like that state (source "joystick"). A Joy message
older than `joy_timeout_s` counts as released, so a dead joy node cannot keep
correcting. Joy messages the mapping cannot read are rejected and counted.
Session buttons (pause, end the episode, save, watch the policy alone) call the
learner's services on their press, deadman or not; the learner's status, each
correction as it lands and each answer show on one status line
(`console.StatusConsole`, plain lines when stdout is not a terminal).
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node
from sensor_msgs.msg import Joy

from taspl_core.nodes.node_main import YamlParameters, spin_node
from taspl_msgs.msg import Correction, TaskState
from taspl_teleop.console import StatusConsole
from taspl_teleop.evdev_joystick import EvdevJoystick
from taspl_teleop.joy_mapping import BadJoyInput, JoyMapping, combine
from taspl_teleop.nodes.common import (
    CORRECTION_TOPIC,
    RELIABLE,
    SENSOR,
    STATE_TOPIC,
    Status,
    correction,
    declare_parameters,
    wall_timer,
)
from taspl_teleop.nodes.learner_link import LearnerLink
from taspl_teleop.session_actions import ButtonEdges, SessionBindings

PARAMETERS = {
    "axes": "axis index per observed dim (-1: none), joy / jstest order",
    "axis_signs": "per observed dim, +1.0 or -1.0: which way of the axis is 'more'",
    "dead_zone": "axis values within +-dead_zone give h = 0",
    "enable_button": "deadman button index: no corrections unless it is held",
    "joy_topic": "sensor_msgs/Joy input ('' to ignore the joy node)",
    "joy_timeout_s": "a Joy message older than this counts as released",
    "use_evdev": "also read the device directly with evdev",
    "evdev_device": "/dev/input/eventN to read, or '' for the first joystick found",
    "evdev_name": "with evdev_device '', only a joystick whose name contains this",
    "evdev_poll_period_s": "how often the evdev device is read",
    "reconnect_period_s": "how often a missing evdev device is looked for",
    "status_period_s": "period of the DiagnosticArray on /diagnostics",
    "pause_button": "button index that pauses and resumes the learner (-1: none)",
    "end_episode_button": "button index that ends the episode now (-1: none)",
    "save_button": "button index that saves the models (-1: none)",
    "watch_button": "button index that switches to execute to watch the policy, and back (-1)",
    "learner_node": "the learner node whose status is shown and whose services the buttons call",
}


class JoystickTeleop(Node):
    """Joy / evdev -> Correction, one per TaskState while enabled (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("joystick")
        p = declare_parameters(self, "taspl_teleop", "joystick", PARAMETERS)
        self.mapping = JoyMapping(
            axes=tuple(p["axes"]),
            signs=tuple(p["axis_signs"]),
            dead_zone=p["dead_zone"],
            enable_button=p["enable_button"],
        )
        self.joy_timeout_s = p["joy_timeout_s"]
        actions = ("pause", "end_episode", "save", "watch")
        buttons = SessionBindings({a: p[f"{a}_button"] for a in actions})
        if self.mapping.enable_button in buttons.inputs.values():
            raise ValueError(f"enable_button {self.mapping.enable_button} is a session button")
        self.edges = ButtonEdges(buttons)  # one pad read twice (joy and evdev) presses once
        self.status = Status(self, p["status_period_s"])
        for key in ("joy_msgs", "rejected_joy", "states", "bad_states", "corrections"):
            self.status.set(key, 0)
        self.status.set("enabled", False)
        self._joy: tuple[list[float], list[int]] | None = None
        self._joy_time = float("-inf")
        self._evdev_input: tuple[list[float], list[int]] | None = None
        self._pub = self.create_publisher(Correction, CORRECTION_TOPIC, RELIABLE)
        self.create_subscription(TaskState, STATE_TOPIC, self._on_state, SENSOR)
        if p["joy_topic"]:
            self.create_subscription(Joy, p["joy_topic"], self._on_joy, SENSOR)
        self.evdev: EvdevJoystick | None = None
        if p["use_evdev"]:
            self.evdev = EvdevJoystick(
                p["evdev_device"],
                p["evdev_name"],
                p["reconnect_period_s"],
                log=self.get_logger().info,
            )
            self.status.set("evdev_connected", False)
            wall_timer(self, p["evdev_poll_period_s"], self._poll_evdev)
        self.get_logger().info(
            f"joystick teacher: axes {list(self.mapping.axes)} (signs "
            f"{list(self.mapping.signs)}), dead zone {self.mapping.dead_zone}, hold button "
            f"{self.mapping.enable_button} to correct; inputs: "
            f"{p['joy_topic'] or 'no joy topic'}{', evdev' if self.evdev else ''}; "
            + "; ".join(line.strip() for line in buttons.help_lines("button"))
        )
        # Last: nothing after it may fail, so the console it draws on is always closed.
        self.console = StatusConsole(sys.stdout, sys.stdout.isatty())
        self.learner = LearnerLink(self, p["learner_node"], self.console, "joystick")

    def _poll_evdev(self) -> None:
        self._evdev_input = self.evdev.poll(time.monotonic())
        self._session_buttons()
        self.status.set("evdev_connected", self.evdev.connected)
        self.status.set("evdev_disconnects", self.evdev.disconnects)

    def _on_joy(self, msg: Joy) -> None:
        self.status.count("joy_msgs")
        snapshot = (list(msg.axes), list(msg.buttons))
        if not self._readable(snapshot, "Joy message"):
            self._joy = None
            return
        self._joy, self._joy_time = snapshot, time.monotonic()
        self._session_buttons()

    def _session_buttons(self) -> None:
        """Session actions on the press of their buttons, on either input (a fresh Joy
        message or the evdev device): a button down on both is one press."""
        joy = self._joy if time.monotonic() - self._joy_time <= self.joy_timeout_s else None
        sources = [src[1] for src in (joy, self._evdev_input) if src is not None]
        width = max((len(b) for b in sources), default=0)
        down = [int(any(b[i] for b in sources if i < len(b))) for i in range(width)]
        for action in self.edges.pressed(down):
            self.learner.act(action)

    def _readable(self, snapshot: tuple[list[float], list[int]], what: str) -> bool:
        try:
            self.mapping.correction(*snapshot, dims=len(self.mapping.axes))
        except BadJoyInput as exc:
            self.status.count("rejected_joy")
            self.get_logger().warning(f"{what} ignored: {exc}", throttle_duration_sec=2.0)
            return False
        return True

    def _on_state(self, state: TaskState) -> None:
        self.status.count("states")
        dims = len(state.observed)
        if dims == 0:
            self.status.count("bad_states")
            self.get_logger().warning(
                "TaskState without observed dims; no correction", throttle_duration_sec=2.0
            )
            return
        joy = self._joy if time.monotonic() - self._joy_time <= self.joy_timeout_s else None
        evdev = (
            self._evdev_input
            if self._evdev_input is not None and self._readable(self._evdev_input, "evdev state")
            else None
        )
        self.learner.observe(state)
        h = combine(*(self.mapping.correction(*src, dims=dims) for src in (joy, evdev) if src))
        self.status.set("enabled", h is not None)
        if h is not None and any(h):
            self._pub.publish(correction(h, state.header.stamp, state.header.frame_id, "joystick"))
            self.learner.sent(h)
            self.status.count("corrections")

    def close(self) -> None:
        """Release the input device (spin_node calls this on the way out)."""
        self.console.close()
        if self.evdev is not None:
            self.evdev.close()


def main(args: list[str] | None = None) -> int:
    return spin_node(
        JoystickTeleop, "joystick", __doc__, args, (YamlParameters("taspl_teleop", PARAMETERS),)
    )


if __name__ == "__main__":
    sys.exit(main())
