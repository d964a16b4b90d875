"""oracle: a simulated teacher on the graph, answering every TaskState exactly once.

It subscribes to /taspl/state (in lockstep reliable, transient-local and
deep, as the tracker publishes: nothing is dropped, nothing sent before it
started is missed) and, for each state, publishes one Correction with the same header
(stamp and frame) on /taspl/correction, source "oracle": all zeros when it
gives no feedback or cannot judge the state, so a learner in lockstep can
wait for it. The decision (dead band, p0 * exp(-beta t), seed) is
`taspl_core.algorithms.oracle_teacher`; the expert is the task's own
(the installed taspl_core.tasks plugins: taspl_sim's car_balance and
object_pulling - the puck's expert knows the task's reference path, as the
person who drew it on the table does), chosen by the state's dim names, or
any module:function.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.node import Node

from taspl_core.algorithms.oracle_teacher import BadState, Expert, SimulatedTeacher
from taspl_core.nodes.node_main import YamlParameters, spin_node
from taspl_core.robot.task_registry import make_task, task_names
from taspl_msgs.msg import Correction, TaskState
from taspl_teleop.nodes.common import (
    CORRECTION_TOPIC,
    LATCHED,
    SENSOR,
    STATE_TOPIC,
    Status,
    correction,
    declare_parameters,
)

PARAMETERS = {
    "expert": "auto (the registered task whose state names match), a task name, or "
    "module:function (s -> desired o minus o)",
    "seed": "seed of the feedback draws: same seed and states, same corrections",
    "lockstep": "read states reliable + transient-local, as the tracker sends them in lockstep "
    "(false: sensor-data QoS)",
    "p0": "feedback probability at the start",
    "beta": "decay of the feedback probability per state answered: p0 * exp(-beta t)",
    "dead_band": "no correction on a dim while |desired - o| <= dead_band * e_o of that dim",
    "custom_e_o": "module:function experts only: e_o per observed dim (the tasks bring theirs)",
    "status_period_s": "period of the DiagnosticArray on /diagnostics",
}


@dataclass(frozen=True)
class Judge:
    """An expert with the state layout it expects (empty names / None observed: unchecked)."""

    name: str
    expert: Expert
    names: tuple[str, ...]
    observed: tuple[int, ...] | None
    e_o: tuple[float, ...]

    def check(self, state: TaskState) -> None:
        if self.names and tuple(state.names) != self.names:
            raise BadState(
                f"state dims {list(state.names)}, the {self.name} expert wants {list(self.names)}"
            )
        if len(state.observed) != len(self.e_o) or (
            self.observed is not None and tuple(state.observed) != self.observed
        ):
            raise BadState(
                f"observed {list(state.observed)}, the {self.name} expert wants "
                f"{list(self.observed or range(len(self.e_o)))}"
            )
        if self.names and len(state.s) != len(self.names):
            raise BadState(f"{len(state.s)} values for {len(self.names)} named dims")


def task_judge(task_name: str) -> Judge:
    """The task's own expert (`expert_difference`) with the state layout of its spec."""
    task = make_task(task_name)
    spec = task.spec
    expert = getattr(task, "expert_difference", None)
    if expert is None:
        raise ValueError(f"task {task_name!r} defines no expert_difference(s)")
    return Judge(task_name, expert, spec.state_names, spec.observed, spec.e_o)


def task_for(names: Sequence[str]) -> str | None:
    """The registered task whose state has exactly these dim names."""
    for name in task_names():
        if tuple(make_task(name).spec.state_names) == tuple(names):
            return name
    return None


def load_callable(spec: str) -> Expert:
    module, _, attr = spec.partition(":")
    if not module or not attr:
        raise ValueError(
            f"expert {spec!r} is neither auto, a task ({task_names()}) nor module:function"
        )
    return getattr(importlib.import_module(module), attr)


class Oracle(Node):
    """TaskState -> exactly one Correction, from a SimulatedTeacher (see the module docstring)."""

    def __init__(self) -> None:
        super().__init__("oracle")
        self.p = declare_parameters(self, "taspl_teleop", "oracle", PARAMETERS)
        self.judge: Judge | None = None
        self.teacher: SimulatedTeacher | None = None
        kind = self.p["expert"]
        if kind in task_names():
            self._use(task_judge(kind))
        elif kind != "auto":
            e_o = tuple(self.p["custom_e_o"])
            self._use(Judge(kind, load_callable(kind), (), None, e_o))
        self.status = Status(self, self.p["status_period_s"])
        for key in ("states", "answered", "feedback", "rejected"):
            self.status.set(key, 0)
        self.status.set("expert", self.judge.name if self.judge else kind)
        self._pub = self.create_publisher(Correction, CORRECTION_TOPIC, LATCHED)
        state_qos = LATCHED if self.p["lockstep"] else SENSOR
        self.create_subscription(
            TaskState,
            STATE_TOPIC,
            self._on_state,
            state_qos,
            event_callbacks=SubscriptionEventCallbacks(incompatible_qos=self._on_incompatible),
        )
        self.get_logger().info(
            f"oracle teacher (expert {kind}, seed {self.p['seed']}, p0 {self.p['p0']}, "
            f"beta {self.p['beta']}): one correction per state on {STATE_TOPIC}"
        )

    def _on_incompatible(self, event: Any) -> None:
        self.status.set("incompatible_state_publishers", event.total_count)
        self.get_logger().error(
            f"a {STATE_TOPIC} publisher's QoS does not match ({event.last_policy_kind.name}): "
            f"no states from it, so no answers. lockstep is {self.p['lockstep']}: true for a "
            "tracker in lockstep (reliable), false for sensor-data QoS"
        )

    def _use(self, judge: Judge) -> None:
        band = [self.p["dead_band"] * e for e in judge.e_o]
        self.judge = judge
        self.teacher = SimulatedTeacher(
            judge.expert, band, self.p["p0"], self.p["beta"], self.p["seed"]
        )

    def _on_state(self, state: TaskState) -> None:
        self.status.count("states")
        h = np.zeros(len(state.observed), dtype=np.int8)
        try:
            if self.judge is None:
                task = task_for(list(state.names))
                if task is None:
                    raise BadState(
                        f"no task has the state dims {list(state.names)}; "
                        "set the 'expert' parameter"
                    )
                self._use(task_judge(task))
                self.status.set("expert", task)
                self.get_logger().info(f"expert: {task}")
            self.judge.check(state)
            h = self.teacher(np.asarray(state.s, dtype=float))
        except BadState as exc:
            self.status.count("rejected")
            self.get_logger().warning(
                f"state not judged, answering zeros: {exc}", throttle_duration_sec=2.0
            )
        self._pub.publish(correction(h, state.header.stamp, state.header.frame_id, "oracle"))
        self.status.count("answered")
        if h.any():
            self.status.count("feedback")
        if self.teacher is not None:
            self.status.set("probability", self.teacher.probability())


def main(args: list[str] | None = None) -> int:
    return spin_node(Oracle, "oracle", __doc__, args, (YamlParameters("taspl_teleop", PARAMETERS),))


if __name__ == "__main__":
    sys.exit(main())
