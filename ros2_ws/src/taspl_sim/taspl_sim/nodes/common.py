"""What the taspl_sim nodes share: defaults from config/<node>.yaml and QoS (taspl_core's),
stamps."""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.node import Node
from std_msgs.msg import Header, UInt32

from taspl_core.graph.node_params import node_parameters
from taspl_core.nodes import qos
from taspl_core.nodes.node_main import declare_yaml_parameters
from taspl_msgs.msg import TaskState

LOCKSTEP_QOS = qos.LOCKSTEP
COMMAND_QOS = qos.RELIABLE
SENSOR_QOS = qos.SENSOR


def defaults(name: str) -> dict[str, Any]:
    """config/<name>.yaml's parameters: the one place the defaults live."""
    return node_parameters("taspl_sim", name)


def declare(node: Node, name: str, descriptions: dict[str, str]) -> dict[str, Any]:
    """Declare every parameter with its YAML default and description; return their values."""
    return declare_yaml_parameters(node, "taspl_sim", name, descriptions)


def stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def task_state(spec: Any, s: Any, ns: int) -> TaskState:
    """s as a TaskState at simulated time `ns`, named, with units, its observed dims marked."""
    return TaskState(
        header=Header(stamp=stamp(ns), frame_id="world"),
        s=[float(v) for v in s],
        names=list(spec.state_names),
        units=list(spec.state_units),
        observed=list(spec.observed),
    )


def stamp_ns(t: Time) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


@dataclass
class HandlingStats:
    """How long a lockstep node takes per command: physics plus publishing, wall and CPU."""

    handled: int = 0
    wall_s: float = 0.0
    cpu_s: float = 0.0

    @contextmanager
    def timing(self) -> Iterator[None]:
        t0, c0 = time.perf_counter(), time.thread_time()
        yield
        self.wall_s += time.perf_counter() - t0
        self.cpu_s += time.thread_time() - c0
        self.handled += 1

    def line(self, substeps: int) -> str:
        """One line: periods handled, ms per period, mj_step/s (wall and thread CPU)."""
        if not self.handled:
            return "lockstep stats: no commands handled"
        steps = self.handled * substeps
        return (
            f"lockstep stats: {self.handled} periods, {self.wall_s / self.handled * 1e3:.3f} ms "
            f"per period, {steps / self.wall_s:.0f} mj_step/s while handling commands (wall), "
            f"{steps / self.cpu_s:.0f} mj_step/s (thread CPU)"
        )


class EpisodeClock:
    """Stamps that run on across episodes: each new episode starts `gap_s` after the last
    one's end, on a control tick (trackers see the gap and restart their filters)."""

    def __init__(self, period_s: float, gap_s: float) -> None:
        self.period_ns, self.gap_ns = round(period_s * 1e9), round(gap_s * 1e9)
        self.offset_ns = 0
        self._started = False

    def now_ns(self, world_time: float) -> int:
        return self.offset_ns + round(world_time * 1e9)

    def next_episode(self, world_time: float) -> None:
        """Call before the world resets to time 0 (the first episode starts at 0)."""
        if self._started:
            end = self.now_ns(world_time) + self.gap_ns
            self.offset_ns = -(-end // self.period_ns) * self.period_ns
        self._started = True

    def new_world(self, world_time: float) -> None:
        """Call before a new world (a variant switch) replaces one now at `world_time`."""
        self.offset_ns = self.now_ns(world_time)


class Rejections:
    """Refused inputs of a node: counted, the count published on `topic` (UInt32), and one
    warning per run of refusals (the first after an accepted input)."""

    def __init__(self, node: Node, topic: str, what: str) -> None:
        self.node, self.what = node, what
        self.count = 0
        self._pub = node.create_publisher(UInt32, topic, 10)
        self._in_run = False

    def reject(self, why: str) -> None:
        self.count += 1
        if not self._in_run:
            self.node.get_logger().warn(f"rejected {self.what} ({why}); {self.count} so far")
        self._in_run = True
        self._pub.publish(UInt32(data=self.count))

    def accepted(self) -> None:
        self._in_run = False
