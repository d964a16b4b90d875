"""What a human teacher hears from the learner and asks of it, shown on its console.

The learner's LearnerStatus (/taspl/status) becomes the status line. Each
correction the teacher sends is echoed on it at once ("x: more", within a control
period of the key) and marked when the learner has applied it ("x: more ✓", from
/taspl/correction_applied; in real time that is the state after, as a correction
applies to the tick in which it is fresh). A session action
(`session_actions.ACTIONS`) is one call of the learner's services, whose answer is
shown on the same line.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from std_srvs.srv import SetBool, Trigger

from taspl_core.method.readout import correction_text, status_text
from taspl_msgs.msg import Correction, LearnerStatus
from taspl_msgs.srv import ModelIO, SetMode
from taspl_teleop.console import StatusConsole
from taspl_teleop.nodes.common import RELIABLE, wall_timer

STATUS_TOPIC = "/taspl/status"
APPLIED_TOPIC = "/taspl/correction_applied"
SERVICE_WAIT_S = 3.0
"""A session action waits this long for the learner's service to be discovered."""
SERVICE_POLL_S = 0.1


class LearnerLink:
    """The learner node named `learner` as one teacher (`source`) sees it on `console`."""

    def __init__(self, node: Node, learner: str, console: StatusConsole, source: str) -> None:
        self.node, self.console, self.source = node, console, source
        learner = "/" + learner.strip("/")
        self.clients = {
            "pause": node.create_client(SetBool, f"{learner}/pause"),
            "end_episode": node.create_client(Trigger, f"{learner}/end_episode"),
            "save": node.create_client(ModelIO, f"{learner}/save_models"),
            "watch": node.create_client(SetMode, f"{learner}/set_mode"),
        }
        self.names: list[str] = []
        """The observed dims' names, for the echo (the teacher sets them from TaskState)."""
        self.status: LearnerStatus | None = None
        self._mode_before_watch = "teach"
        self._waiting: list[tuple[str, float]] = []
        wall_timer(node, SERVICE_POLL_S, self._send_ready)
        node.create_subscription(LearnerStatus, STATUS_TOPIC, self._on_status, RELIABLE)
        node.create_subscription(Correction, APPLIED_TOPIC, self._on_applied, RELIABLE)
        console.show(status=f"waiting for the learner on {STATUS_TOPIC}")

    def _on_status(self, msg: LearnerStatus) -> None:
        self.status = msg
        self.console.show(status=status_text(msg), key=(msg.episode, msg.mode, msg.paused))

    def observe(self, state: Any) -> None:
        """Name the echo's dims after a TaskState's observed dims."""
        self.names = [
            state.names[i] if i < len(state.names) else f"dim {i}" for i in state.observed
        ]

    def sent(self, h: list[int]) -> None:
        """The teacher has just sent correction `h`."""
        self.console.show(event=correction_text(h, self.names))

    def _on_applied(self, msg: Correction) -> None:
        who = "" if msg.source == self.source else f"{msg.source}: "
        self.console.show(event=f"{who}{correction_text(list(msg.h), self.names)} ✓")

    def act(self, action: str) -> None:
        """Ask the learner for `action`; its answer shows on the console when it comes. A
        service not discovered yet (the learner just started) is waited for up to
        SERVICE_WAIT_S: a request sent before it matched would be lost."""
        self._waiting.append((action, time.monotonic() + SERVICE_WAIT_S))
        self._send_ready()

    def _send_ready(self) -> None:
        now, waiting, self._waiting = time.monotonic(), self._waiting, []
        for action, deadline in waiting:
            client = self.clients[action]
            if client.service_is_ready():
                future = client.call_async(self._request(action))
                future.add_done_callback(lambda done, a=action: self._answered(a, done))
            elif now < deadline:
                self._waiting.append((action, deadline))
            else:
                self.console.show(event=f"{action}: no {client.srv_name} (is the learner up?)")

    def _request(self, action: str) -> Any:
        status = self.status
        if action == "pause":
            return SetBool.Request(data=not (status is not None and status.paused))
        if action == "save":
            return ModelIO.Request(path="", which="both")
        if action == "watch":
            mode = status.mode if status is not None else ""
            if mode == "execute":
                return SetMode.Request(mode=self._mode_before_watch)
            if mode:
                self._mode_before_watch = mode
            return SetMode.Request(mode="execute")
        return Trigger.Request()

    def _answered(self, action: str, future: Any) -> None:
        if future.cancelled() or future.exception() is not None:
            self.console.show(event=f"{action}: no answer ({future.exception()})")
            return
        reply = future.result()
        self.console.show(event=f"{action}: {reply.message or ('ok' if reply.success else '?')}")
