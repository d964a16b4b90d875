"""Small helpers for the teleop graph tests: states, statuses, a node on a pseudo-terminal."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import termios
import threading
from collections.abc import Callable, Sequence
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from taspl_msgs.msg import TaskState
from tests.rosgraph import NodeProcess, RosGraph

LOCKSTEP = QoSProfile(
    depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
)
"""What the sim and the tracker publish with in lockstep (taspl_sim.nodes.common)."""

CAR_NAMES = ["x", "xdot", "theta", "thetadot"]
PUCK_NAMES = ["x_p", "y_p", "d", "phi"]


def state(i: int, s: Sequence[float], names: Sequence[str] = CAR_NAMES) -> TaskState:
    """A TaskState numbered i (stamp i s, frame 'world') observing dims 0 and 1."""
    msg = TaskState(s=[float(v) for v in s], names=list(names), observed=[0, 1])
    msg.header.stamp = Time(sec=i, nanosec=0)
    msg.header.frame_id = "world"
    return msg


def status(msgs: list[DiagnosticArray], node: str) -> dict[str, str]:
    """The newest key/values a node published on /diagnostics (empty before its first)."""
    for msg in reversed(msgs):
        for st in msg.status:
            if st.name == node:
                return {kv.key: kv.value for kv in st.values}
    return {}


def wait_status(
    graph: RosGraph, msgs: list[DiagnosticArray], node: str, key: str, value: str
) -> None:
    graph.wait_until(lambda: status(msgs, node).get(key) == value, 20, f"{node} {key}={value}")


def counter(msgs: list[DiagnosticArray], node: str, key: str) -> int:
    return int(status(msgs, node).get(key, "0"))


def fresh_status(graph: RosGraph, msgs: list[DiagnosticArray], node: str) -> dict[str, str]:
    """A status the node published after this call began: the second one to arrive after it
    (the first may have been on its way already)."""
    start = len(msgs)

    def two_new() -> bool:
        return sum(any(st.name == node for st in m.status) for m in msgs[start:]) >= 2

    graph.wait_until(two_new, 20, f"two fresh statuses of {node}")
    return status(msgs, node)


def send_counted(
    graph: RosGraph,
    msgs: list[DiagnosticArray],
    node: str,
    key: str,
    publish: Callable[[], None],
    repeat: bool = False,
) -> None:
    """Publish once and wait until the node's `key` counter has gone up.

    The count to beat is read from a fresh status, so an earlier message the
    status had not shown yet cannot pass for this one. With `repeat`,
    publish again until it is counted: for the first message on a
    best-effort link, which may go out before the node's reader has matched.
    """
    before = int(fresh_status(graph, msgs, node).get(key, "0"))
    publish()

    def counted() -> bool:
        if counter(msgs, node, key) > before:
            return True
        if repeat:
            publish()
        return False

    graph.wait_until(counted, 20, f"{node} {key} > {before}")


class PtyProcess(NodeProcess):
    """An executable whose stdin/stdout/stderr is the slave side of a pseudo-terminal.

    What it prints is copied from the master side into its log file, so
    `wait_for_log` works; `type` sends keystrokes. Registered with the graph,
    so it is torn down with it.
    """

    def __init__(self, graph: RosGraph, cmd: Sequence[str], name: str) -> None:
        self.master, self.slave = os.openpty()
        self.initial_attrs = termios.tcgetattr(self.slave)
        log_path = graph.workdir / f"{name}-{len(graph.processes)}.log"
        log_path.touch()
        popen = subprocess.Popen(
            list(cmd),
            env=graph.env,
            stdin=self.slave,
            stdout=self.slave,
            stderr=self.slave,
            start_new_session=True,
            cwd=graph.workdir,
        )
        super().__init__(name, popen, log_path)
        graph.processes.append(self)
        self._copier = threading.Thread(target=self._copy, args=(log_path,), daemon=True)
        self._copier.start()

    def _copy(self, log_path: Path) -> None:
        with log_path.open("ab") as log:
            while True:
                try:
                    data = os.read(self.master, 4096)
                except OSError:
                    return
                if not data:
                    return
                log.write(data)
                log.flush()

    def type(self, keys: bytes) -> None:
        os.write(self.master, keys)

    def signal(self, sig: signal.Signals) -> None:
        os.killpg(self.popen.pid, sig)

    def close_pty(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)
