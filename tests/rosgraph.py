"""A ROS 2 graph under test: real node processes over DDS, isolated per test.

Every graph gets its own ROS_DOMAIN_ID (reserved through domain_coordinator,
so parallel test runs never share one) and localhost-only discovery, so a
test hears nothing but its own processes. Processes are started in their own
session and torn down as a group, SIGINT first, so no orphan outlives a test.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path
from typing import Any

import domain_coordinator
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
REPLY_RETRY_S = 3.0
"""A service call's wait for its reply before it asks again (RosGraph.call)."""
TRUST_ANY = ("-p", "trusted_publishers:=['*']")
"""For a sim or cartesian_controller that a test drives itself: obey any publisher."""


class NodeProcess:
    """One spawned executable; its output goes to a log file the test can read."""

    def __init__(self, name: str, popen: subprocess.Popen, log_path: Path) -> None:
        self.name = name
        self.popen = popen
        self.log_path = log_path

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def wait_for_log(self, text: str, timeout: float = 20.0) -> str:
        """Block until `text` appears in the process output; return the output."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            out = self.log()
            if text in out:
                return out
            if not self.alive():
                break
            time.sleep(0.05)
        raise TimeoutError(
            f"{self.name}: {text!r} not printed within {timeout}s. Output:\n{self.log()}"
        )

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT the process group (a clean ROS shutdown), SIGKILL if it lingers."""
        if self.alive():
            with suppress(ProcessLookupError):
                os.killpg(self.popen.pid, signal.SIGINT)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait(5)
        return self.popen.returncode


class RosGraph:
    """Processes plus an in-test rclpy node, all on one private ROS domain."""

    def __init__(self, domain_id: int, workdir: Path) -> None:
        self.domain_id = domain_id
        self.workdir = workdir
        self.env = dict(os.environ)
        self.env.update(
            ROS_DOMAIN_ID=str(domain_id),
            ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
            PYTHONUNBUFFERED="1",
            RCUTILS_LOGGING_BUFFERED_STREAM="0",
        )
        self.processes: list[NodeProcess] = []
        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = Node(f"test_probe_{os.getpid()}", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._lock = threading.Lock()
        self._spinning = True
        self._spin_thread = threading.Thread(target=self._spin, daemon=True)
        self._spin_thread.start()

    def _spin(self) -> None:
        while self._spinning and self.context.ok():
            with self._lock:
                self.executor.spin_once(timeout_sec=0.01)
            time.sleep(0)

    def spawn(self, cmd: Sequence[str], name: str | None = None, **env: str) -> NodeProcess:
        """Start an executable (a console script on PATH) in its own process group."""
        name = name or Path(cmd[0]).name
        log_path = self.workdir / f"{name}-{len(self.processes)}.log"
        log = log_path.open("wb")
        popen = subprocess.Popen(
            list(cmd),
            env={**self.env, **env},
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            cwd=self.workdir,
        )
        log.close()
        proc = NodeProcess(name, popen, log_path)
        self.processes.append(proc)
        return proc

    def publisher(self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE) -> Any:
        with self._lock:
            return self.node.create_publisher(msg_type, topic, qos)

    @contextmanager
    def subscription(
        self, msg_type: type, topic: str, qos: QoSProfile = RELIABLE
    ) -> Iterator[list[Any]]:
        """Collect every message on `topic` into a list while the block runs."""
        received: list[Any] = []
        with self._lock:
            sub = self.node.create_subscription(msg_type, topic, received.append, qos)
        try:
            yield received
        finally:
            with self._lock:
                self.node.destroy_subscription(sub)

    def wait_for_subscribers(self, publisher: Any, count: int = 1, timeout: float = 20.0) -> None:
        self.wait_until(
            lambda: publisher.get_subscription_count() >= count,
            timeout,
            f"{count} subscriber(s) on {publisher.topic_name}",
        )

    def wait_for_topic(self, topic: str, timeout: float = 20.0) -> list[str]:
        """Wait until some process advertises `topic`; return its type names."""
        found: list[str] = []

        def advertised() -> bool:
            with self._lock:
                names = dict(self.node.get_topic_names_and_types())
            found[:] = names.get(topic, [])
            return bool(found)

        self.wait_until(advertised, timeout, f"topic {topic}")
        return found

    def wait_until(self, predicate: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return
            dead = [p for p in self.processes if not p.alive()]
            if dead:
                logs = "\n".join(
                    f"--- {p.name} (exit {p.popen.returncode}):\n{p.log()}" for p in dead
                )
                raise RuntimeError(f"waiting for {what}, a process died:\n{logs}")
            time.sleep(0.02)
        logs = "\n".join(f"--- {p.name}:\n{p.log()[-3000:]}" for p in self.processes)
        raise TimeoutError(f"no {what} within {timeout}s\n{logs}")

    def call(self, srv_type: type, name: str, request: Any, timeout: float = 20.0) -> Any:
        """Call service `name` from the probe node; its response. Asked again after
        REPLY_RETRY_S without a reply, as the learner asks for its resets: a server that has
        not yet matched a new client's reply reader drops the reply after 100 ms (rmw_fastrtps
        "failed to send response (timeout)"), which a loaded machine sees. A request that was
        carried out all the same is then answered as a second one (pause: "already paused"),
        which the test sees as a failure, never as a pass it did not earn."""
        client = self.node.create_client(srv_type, name)
        assert client.wait_for_service(timeout_sec=timeout), f"no service {name}"
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            wait = min(REPLY_RETRY_S, deadline - time.monotonic())
            try:
                self.wait_until(future.done, wait, f"reply of {name}")
                return future.result()
            except TimeoutError:
                client.remove_pending_request(future)
                if time.monotonic() >= deadline:
                    raise

    def shutdown(self) -> None:
        for proc in reversed(self.processes):
            proc.stop()
        self._spinning = False
        self._spin_thread.join(5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


def _random_selector() -> Callable[[], int]:
    start = random.randrange(100)
    counter = iter(range(start, start + 100))
    return lambda: next(counter) % 100 + 1


@contextmanager
def ros_graph(workdir: Path) -> Iterator[RosGraph]:
    """A RosGraph on a ROS domain reserved for the duration of the block."""
    # domain_coordinator retries on OSError raised inside its block; keep a
    # test's own OSError out of that loop and re-raise it afterwards.
    failure: OSError | None = None
    with domain_coordinator.domain_id(selector=_random_selector()) as domain_id:
        graph = RosGraph(domain_id, workdir)
        try:
            yield graph
        except OSError as exc:
            failure = exc
        finally:
            graph.shutdown()
    if failure is not None:
        raise failure
