"""bringup's supervisor: a dying node takes the graph down; a stop stops everything."""

from __future__ import annotations

import os
import re
import shutil
import signal
import threading
import time
from pathlib import Path

import pytest

from taspl_core.graph.description import NodeSpec
from taspl_core.graph.supervisor import Supervisor

pytestmark = pytest.mark.graph


def _echo(name: str) -> NodeSpec:
    return NodeSpec("taspl_core", "dds_roundtrip", name, arguments=("echo",))


def _supervisor(graph, lines: list[str]) -> Supervisor:
    return Supervisor(lambda spec: Path(shutil.which(spec.executable)), graph.env, lines.append)


def test_a_dead_node_stops_the_graph(graph) -> None:
    lines: list[str] = []
    sup = _supervisor(graph, lines)
    sup.start([_echo("first"), _echo("second")])
    graph.wait_until(lambda: len(graph.node.get_node_names()) >= 3, 20, "both nodes")
    os.kill(sup.running[0].popen.pid, signal.SIGKILL)
    status = sup.wait()
    assert status == -signal.SIGKILL
    assert all(r.popen.poll() is not None for r in sup.running)
    assert sup.running[1].popen.returncode == 0  # stopped with SIGINT, cleanly
    assert any("first died with status -9; stopping the whole graph" in line for line in lines)


def test_requested_stop_ends_every_node_cleanly(graph) -> None:
    lines: list[str] = []
    sup = _supervisor(graph, lines)
    sup.start([_echo("a"), _echo("b")])
    graph.wait_until(lambda: len(graph.node.get_node_names()) >= 3, 20, "both nodes")
    threading.Timer(0.5, sup.request_stop).start()
    start = time.monotonic()
    assert sup.wait() == 0
    assert time.monotonic() - start < 10
    assert [r.popen.returncode for r in sup.running] == [0, 0]


def test_a_hung_up_terminal_stops_every_node_of_bringup(graph, tmp_path: Path) -> None:
    """Closing the terminal sends bringup SIGHUP; its nodes, in their own sessions, hear
    nothing of it: bringup must stop them, or a closed window leaves a robot's nodes up."""
    bringup = graph.spawn(
        ["bringup", "--teacher", "none", "--mode", "execute", "--explore-steps", "0",
         "--checkpoint-dir", str(tmp_path / "models")]
    )  # fmt: skip
    log = bringup.wait_for_log("learner ready", timeout=60)
    pids = [int(pid) for pid in re.findall(r"started \S+ as \S+ \(pid (\d+)\)", log)]
    assert len(pids) >= 4
    os.kill(bringup.pid, signal.SIGHUP)
    assert bringup.popen.wait(30) == 0

    def gone(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] == "Z"

    graph.wait_until(lambda: all(gone(pid) for pid in pids), 20, "every node stopped")
