"""keyboard: corrections from a raw terminal (works over SSH) or a MuJoCo viewer window.

Each observed dim has a key pair ("more" / "less", config/keyboard.yaml). On
every TaskState on /taspl/state the node asks `HeldKeys` which dims the keys
act on and, if any, publishes one Correction stamped like that state on
/taspl/correction (source "keyboard"); ticks without a key publish nothing.
Keys come from the terminal on stdin when it is one, and as GLFW key codes
(std_msgs/Int32) on `viewer_key_topic`, which the sim's viewer forwards.
Session keys (pause, end the episode, save, watch the policy alone) call the
learner's services (`learner_link.LearnerLink`). The bottom line of the terminal
shows the learner's status, each correction as it lands and each session key's
answer (`console.StatusConsole`; plain lines when stdout is not a terminal).
Ctrl-C or Ctrl-D quits; "?" prints the help again. The terminal is restored
on every exit path.
"""

from __future__ import annotations

import contextlib
import sys
import time

from rclpy.node import Node
from std_msgs.msg import Int32

from taspl_core.nodes.node_main import YamlParameters, spin_node
from taspl_msgs.msg import Correction, TaskState
from taspl_teleop.console import StatusConsole
from taspl_teleop.keys import HeldKeys, KeyDecoder, KeyMap, glfw_key_name, normalize_key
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
from taspl_teleop.session_actions import KeyPresses, SessionBindings
from taspl_teleop.terminal import RawTerminal

PARAMETERS = {
    "more_keys": "per observed dim, the comma-separated keys that mean h = +1",
    "less_keys": "per observed dim, the comma-separated keys that mean h = -1",
    "repeat_interval_s": "same-key bytes closer than this are autorepeat: the key is held",
    "release_s": "a held key counts as released this long after its last byte",
    "tap_timeout_s": "a tap no state consumed within this time is dropped",
    "poll_period_s": "how often the terminal is read",
    "viewer_key_topic": "GLFW key codes (std_msgs/Int32) from a MuJoCo viewer window",
    "status_period_s": "period of the DiagnosticArray on /diagnostics",
    "pause_key": "the key that pauses and resumes the learner ('' for none)",
    "end_episode_key": "the key that ends the episode now ('' for none)",
    "save_key": "the key that saves the models ('' for none)",
    "watch_key": "the key that switches to execute to watch the policy, and back ('' for none)",
    "session_key_debounce_s": "bytes of one session key closer than this are one press",
    "learner_node": "the learner node whose status is shown and whose services the keys call",
}
QUIT_KEYS = ("ctrl-d",)
HELP_KEY = "?"


class KeyboardTeleop(Node):
    """Keys -> Correction, one per TaskState while a key acts (see the module docstring)."""

    def __init__(self, terminal: RawTerminal | None, console: StatusConsole) -> None:
        super().__init__("keyboard")
        p = declare_parameters(self, "taspl_teleop", "keyboard", PARAMETERS)
        self.keymap = KeyMap(p["more_keys"], p["less_keys"])
        keys = {a: normalize_key(p[f"{a}_key"]) for a in ("pause", "end_episode", "save", "watch")}
        self.session_keys = SessionBindings(keys)
        if clash := [k for k in self.session_keys.inputs.values() if self.keymap.action(k)]:
            raise ValueError(f"session keys {clash} are also correction keys")
        self.session_presses = KeyPresses(p["session_key_debounce_s"])
        self.console = console
        self.held = HeldKeys(p["repeat_interval_s"], p["release_s"], p["tap_timeout_s"])
        self.terminal = terminal
        self.decoder = KeyDecoder()
        self.quit_requested = False
        self._dim_names: list[str] = []
        self._dim_labels: list[str] = []
        self.status = Status(self, p["status_period_s"])
        for key in ("keys", "unknown_keys", "corrections", "states", "bad_states"):
            self.status.set(key, 0)
        self.status.set("terminal", terminal is not None)
        self._pub = self.create_publisher(Correction, CORRECTION_TOPIC, RELIABLE)
        self.create_subscription(TaskState, STATE_TOPIC, self._on_state, SENSOR)
        self.create_subscription(Int32, p["viewer_key_topic"], self._on_viewer_key, 10)
        self.learner = LearnerLink(self, p["learner_node"], console, "keyboard")
        if terminal is not None:
            wall_timer(self, p["poll_period_s"], self._poll_terminal)
        else:
            self.get_logger().warning(
                f"stdin is not a terminal: reading keys only from {p['viewer_key_topic']}"
            )
        self._print_help()

    def _print_help(self) -> None:
        lines = [
            "TaSPL keyboard teacher: tap a key for one correction, hold it for a stream.",
            *(self.keymap.help_lines(self._dim_labels) if self._dim_labels else []),
            *self.session_keys.help_lines(),
            "  ? help again, Ctrl-C or Ctrl-D quit.",
        ]
        if not self._dim_names:
            lines.append(
                f"  (the keys of the task's dims come with its first state on {STATE_TOPIC})"
            )
        self.console.print("\n".join(lines))

    def _poll_terminal(self) -> None:
        try:
            data = self.terminal.read_available()
        except EOFError:
            self.get_logger().info("terminal closed; stopping")
            self.quit_requested = True
            return
        keys = self.decoder.feed(data) if data else self.decoder.flush()
        now = time.monotonic()
        for key in keys:
            self.handle_key(key, now)

    def _on_viewer_key(self, msg: Int32) -> None:
        self.handle_key(glfw_key_name(msg.data), time.monotonic())

    def handle_key(self, key: str, now: float) -> None:
        self.status.count("keys")
        if key in QUIT_KEYS:
            self.quit_requested = True
            return
        if key == HELP_KEY:
            self._print_help()
            return
        if (session_action := self.session_keys.action(key)) is not None:
            if self.session_presses.fresh(key, now):
                self.learner.act(session_action)
            return
        action = self.keymap.action(key)
        if action is None:
            self.status.count("unknown_keys")
            self.get_logger().warning(
                f"key '{key}' is not mapped (press ? for the keys); ignored",
                throttle_duration_sec=2.0,
            )
            return
        self.held.press(action, now)

    def _on_state(self, state: TaskState) -> None:
        self.status.count("states")
        dims = len(state.observed)
        if dims == 0 or any(i >= len(state.s) for i in state.observed):
            self.status.count("bad_states")
            self.get_logger().warning(
                f"TaskState with observed {list(state.observed)} over {len(state.s)} dims; "
                "no correction for it",
                throttle_duration_sec=2.0,
            )
            return
        self.learner.observe(state)
        if (names := self.learner.names) != self._dim_names:
            units = [state.units[i] if i < len(state.units) else "" for i in state.observed]
            self._dim_names = names
            self._dim_labels = [f"{n} [{u}]" if u else n for n, u in zip(names, units, strict=True)]
            self._print_help()
        h = self.held.tick(dims, time.monotonic())
        if any(h):
            self._pub.publish(correction(h, state.header.stamp, state.header.frame_id, "keyboard"))
            self.learner.sent(h)
            self.status.count("corrections")

    def close(self) -> None:
        """The terminal and its status row back before rclpy's teardown, which a watchdog
        may cut short (main's ExitStack does it again, harmlessly)."""
        self.console.close()
        if self.terminal is not None:
            self.terminal.close()


def main(args: list[str] | None = None) -> int:
    help_ = (YamlParameters("taspl_teleop", PARAMETERS),)
    with contextlib.ExitStack() as restore:  # the terminal is put back on every way out
        terminal = (
            restore.enter_context(RawTerminal(sys.stdin.fileno())) if sys.stdin.isatty() else None
        )
        console = StatusConsole(sys.stdout, sys.stdout.isatty())
        restore.callback(console.close)
        return spin_node(
            lambda: KeyboardTeleop(terminal, console),
            "keyboard",
            __doc__,
            args,
            help_,
            done=lambda node: node.quit_requested,
        )


if __name__ == "__main__":
    sys.exit(main())
