"""How the learner's next episode starts: the simulator's reset (asked again if no reply
comes: a reply sent before the server matched this client's reader is lost, a known DDS
start-up race), or on a real robot a person's call to ~/next_episode."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.clock import Clock
from rclpy.node import Node
from std_srvs.srv import Trigger

from taspl_core.method.learner_session import EpisodeGate, stamp_key
from taspl_msgs.srv import ResetEpisode

RETRY_S = 3.0
MATCH_POLL_S = 0.05


class ResetRequester:
    """One ResetEpisode call at a time; `on_reply(response)` gets the first reply to it."""

    def __init__(self, node: Node, service: str, clock: Clock, on_reply: Callable) -> None:
        self.node, self.clock, self.on_reply = node, clock, on_reply
        self.client = node.create_client(ResetEpisode, service)
        self._future = self._retry = None
        self._seed = 0

    def when_matched(self, missing: Callable[[], list[str]], then: Callable[[], None]) -> None:
        """Call `then` (which asks for the reset) once `missing()` names no one: a lockstep
        step published before its reader matched would be lost and the loop would wait
        forever (every 5 s a line says who is still missing)."""
        polls = 0

        def poll() -> None:
            nonlocal polls
            if who := missing():
                polls += 1
                if polls % round(5.0 / MATCH_POLL_S) == 0:
                    self.node.get_logger().warning(f"waiting for {' and '.join(who)}")
                return
            self.node.destroy_timer(timer)
            then()

        timer = self.node.create_timer(MATCH_POLL_S, poll, clock=self.clock)

    def request(self, seed: int) -> None:
        """Reset with `seed`; SystemExit(1) if no such service appears within 10 s."""
        if not self.client.wait_for_service(timeout_sec=10.0):
            self.node.get_logger().error(f"no reset service {self.client.srv_name}; stopping")
            raise SystemExit(1)
        self._seed = seed
        self._send()

    def _send(self) -> None:
        self._cancel_retry()
        self._future = self.client.call_async(ResetEpisode.Request(seed=self._seed))
        self._future.add_done_callback(self._done)
        self._retry = self.node.create_timer(RETRY_S, self._late, clock=self.clock)

    def _late(self) -> None:
        if self._future is not None and not self._future.done():
            self.client.remove_pending_request(self._future)
            self.node.get_logger().warning(f"no reply from {self.client.srv_name}; asking again")
            self._send()
        else:
            self._cancel_retry()

    def _cancel_retry(self) -> None:
        if self._retry is not None:
            self.node.destroy_timer(self._retry)
            self._retry = None

    def _done(self, future) -> None:
        if future is not self._future or future.cancelled():
            return
        self._cancel_retry()
        self._future = None
        self.on_reply(future.result())


class EpisodeStarter:
    """Starts each episode and admits the states that belong to it (`EpisodeGate`):
    through `reset_service` when one is named, else through ~/next_episode."""

    def __init__(
        self, node: Node, reset_service: str, clock: Clock, on_state: Callable[[Any], None]
    ) -> None:
        self.node, self.on_state = node, on_state
        self.gate = EpisodeGate()
        self.reset = None
        if reset_service:
            self.reset = ResetRequester(node, reset_service, clock, self._reset_done)
        node.create_service(Trigger, "~/next_episode", self._on_next_episode)

    def admit(self, msg: Any) -> bool:
        return self.gate.admit(stamp_key(msg.header.stamp), msg)

    def start_when_matched(self, missing: Callable[[], list[str]], start: Callable) -> None:
        """Lockstep: hold the simulator's start-up state until `missing()` is empty and
        the first reset is asked for (`start`); without a reset service, start now."""
        if self.reset is None:
            return start()
        self.gate.close()
        self.reset.when_matched(missing, start)

    def start(self, number: int, seed: int) -> None:
        """Episode `number`: reset the simulator with `seed`, or wait for ~/next_episode."""
        self.gate.close()
        if self.reset is None:
            self.node.get_logger().info(f"call ~/next_episode to start episode {number}")
        else:
            self.reset.request(seed)

    def _reset_done(self, response: ResetEpisode.Response) -> None:
        if not response.success:
            self.node.get_logger().error(f"reset failed: {response.message}")
            raise SystemExit(1)
        self._open(stamp_key(response.state.header.stamp))

    def _open(self, stamp: tuple[int, int]) -> None:
        if (held := self.gate.open(stamp)) is not None:
            self.on_state(held)

    def _on_next_episode(self, request: Trigger.Request, response: Trigger.Response):
        self._open((0, 0))
        response.success, response.message = True, "episode starts"
        return response
